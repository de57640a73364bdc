//! Seed 000's figures that need no recording: figure 5.2 (the velocity and force ellipses of
//! the planar 2R of its example, w = L1·L2·|sin θ2|) and figure 5.9 (the regularisation
//! δ(w) = δ0·(1 − w/w0)² below w0), both from the core's own functions.

use std::path::Path;

use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::{planar_force_ellipse, projected_velocity_ellipse, ManipulabilityWorkspace};
use manipulator_core::redundancy::Regularisation;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::{arm_points, ellipse_outline, err, Drawn};

/// The seed's 2R; it gives no lengths: L1 = L2 = 1 m here, as the planar 3R's first links.
const PLANAR_2R: &str = r#"<robot name="planar2r"><link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="theta1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-4" upper="4" velocity="1" effort="1"/></joint>
  <joint name="theta2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-4" upper="4" velocity="1" effort="1"/></joint>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="1 0 0"/></joint></robot>"#;

/// θ2 of the drawn configurations (degrees); θ1 = −θ2/2 puts the tip on the x axis.
const THETA2_DEG: [f64; 5] = [20.0, 50.0, 90.0, 130.0, 160.0];

pub fn write(out: &Path) -> Result<(), String> {
    let model = RobotModel::from_urdf_str(PLANAR_2R, "base", "tip").map_err(|e| e.to_string())?;
    svg_and_png!(&out.join("seed_fig5_2"), 1500, 700, |a: &DrawingArea<_, Shift>| -> Drawn {
        a.fill(&WHITE).map_err(err)?;
        let rows = a.split_evenly((2, 1));
        draw_2r_row(&rows[0], &model, false)?;
        draw_2r_row(&rows[1], &model, true)
    });
    svg_and_png!(&out.join("seed_fig5_9"), 700, 450, |a: &DrawingArea<_, Shift>| draw_regularisation(a));
    Ok(())
}

/// One row of figure 5.2: the arm at each θ2 with its tip's velocity ellipse (σi·Ui, `force`
/// false) or force ellipse (Ui/σi), all at one scale so that the sizes compare.
fn draw_2r_row<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, model: &RobotModel, force: bool) -> Drawn {
    let title = if force {
        "b) force ellipses {F : ‖Jᵀ F‖ ≤ 1}, axes Ui/σi (N per N·m, × 0.25)"
    } else {
        "a) velocity ellipses {J q̇ : ‖q̇‖ ≤ 1}, axes σi·Ui (m/s per rad/s, × 0.5)"
    };
    let scale = if force { 0.25 } else { 0.5 };
    let (title_area, panels) = area.split_vertically(28);
    title_area.titled(title, ("sans-serif", 16)).map_err(err)?;
    let mut kin = KinematicsData::new(model);
    let mut ws = ManipulabilityWorkspace::new(model, TaskSpace::of_kind(TaskKind::PlanarPosition));
    for (panel, deg) in panels.split_evenly((1, THETA2_DEG.len())).iter().zip(THETA2_DEG) {
        let t2 = deg.to_radians();
        let q = [-t2 / 2.0, t2];
        fk_and_jacobian(model, &mut kin, &q);
        let arm = arm_points(model, &mut kin, &q, [0, 1]);
        let ellipse =
            if force { planar_force_ellipse(&kin, [0, 1]) } else { Some(projected_velocity_ellipse(&kin, [0, 1])) };
        ws.load_task_jacobian(&kin);
        let caption = format!("θ2 = {deg}°, w = {:.3}", ws.yoshikawa());
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, ("sans-serif", 14))
            .margin(6)
            .build_cartesian_2d(-0.4..2.4, -1.4..1.4)
            .map_err(err)?;
        chart.configure_mesh().disable_mesh().draw().map_err(err)?;
        let blue = RGBColor(40, 60, 200);
        chart
            .draw_series(arm.windows(2).map(|l| PathElement::new(vec![l[0], l[1]], blue.stroke_width(3))))
            .map_err(err)?;
        chart.draw_series(arm.iter().map(|&p| Circle::new(p, 4, blue.filled()))).map_err(err)?;
        if let Some(e) = ellipse {
            let outline = ellipse_outline(*arm.last().unwrap(), &e, scale, 90);
            chart.draw_series(LineSeries::new(outline, RGBColor(230, 120, 0).stroke_width(2))).map_err(err)?;
        }
    }
    Ok(())
}

/// Figure 5.9: δ/δ0 against w/w0 (the curve does not depend on δ0 and w0 otherwise).
fn draw_regularisation<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> Drawn {
    area.fill(&WHITE).map_err(err)?;
    let r = Regularisation { delta0: 1.0, w0: 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption("regularisation of J·Jᵀ: δ = δ0·(1 − w/w0)² for w < w0, else 0", ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..1.5, 0.0..1.05)
        .map_err(err)?;
    chart.configure_mesh().x_desc("w / w0").y_desc("δ / δ0").draw().map_err(err)?;
    let curve = (0..=300).map(|i| {
        let w = i as f64 * 1.5 / 300.0;
        (w, r.delta(w))
    });
    chart.draw_series(LineSeries::new(curve, RGBColor(40, 60, 200).stroke_width(2))).map_err(err)?;
    Ok(())
}
