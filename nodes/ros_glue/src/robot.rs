//! Which robot a node works on: `robot` (an embedded name: planar3r, vp6242, panda) or
//! `urdf_file` (a path), with `base_link` and `tip_link`.

use manipulator_core::robots::ROBOTS;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;

use crate::params::{ParamError, Params};

pub fn load_model(p: &mut Params) -> Result<RobotModel, ParamError> {
    let robot = p.string("robot", "planar3r")?;
    let file = p.string("urdf_file", "")?;
    let defaults = ROBOTS.iter().find(|r| r.0 == robot);
    if file.is_empty() && defaults.is_none() {
        let names: Vec<&str> = ROBOTS.iter().map(|r| r.0).collect();
        return Err(ParamError(format!(
            "parameter 'robot' must be one of {names:?} (or set 'urdf_file'), got '{robot}'"
        )));
    }
    let base = p.string("base_link", defaults.map_or("base_link", |d| d.2))?;
    let tip = p.string("tip_link", defaults.map_or("tool0", |d| d.3))?;
    let model = if file.is_empty() {
        let (_, urdf, _, _) = defaults.unwrap();
        RobotModel::from_urdf_str(urdf, &base, &tip)
    } else {
        RobotModel::from_urdf_file(std::path::Path::new(&file), &base, &tip)
    };
    let model = model
        .map_err(|e| ParamError(format!("robot model ({}): {e}", if file.is_empty() { &robot } else { &file })))?;
    Ok(model)
}

/// The URDF text of the configured robot (for /robot_description).
pub fn urdf_text(p: &mut Params) -> Result<String, ParamError> {
    let robot = p.string("robot", "planar3r")?;
    let file = p.string("urdf_file", "")?;
    if file.is_empty() {
        ROBOTS
            .iter()
            .find(|r| r.0 == robot)
            .map(|r| r.1.to_string())
            .ok_or_else(|| ParamError(format!("no embedded robot '{robot}'")))
    } else {
        std::fs::read_to_string(&file).map_err(|e| ParamError(format!("urdf_file '{file}': {e}")))
    }
}

pub fn load_task(p: &mut Params) -> Result<(TaskKind, TaskSpace), ParamError> {
    let t = p.choice("task", "pose", &["pose", "position", "planar", "planar_position"])?;
    let kind = match t.as_str() {
        "pose" => TaskKind::Pose,
        "position" => TaskKind::Position,
        "planar" => TaskKind::Planar,
        _ => TaskKind::PlanarPosition,
    };
    Ok((kind, TaskSpace::of_kind(kind)))
}
