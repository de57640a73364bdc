//! plot_run on a synthetic recording: every figure written as SVG and PNG, the arm drawn at the
//! asked instants, projections for a spatial arm, and clear errors for bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::robots::embedded;

/// A send_goal-style CSV of `robot` moving linearly from `a` to `b` in 1 s at 1 kHz.
fn recording(dir: &Path, robot: &str, a: &[f64], b: &[f64]) -> PathBuf {
    let model = embedded(robot).unwrap();
    let mut kin = KinematicsData::new(&model);
    let names: Vec<&str> = model.joint_names().collect();
    let mut s = String::from("t");
    for n in &names {
        s += &format!(",q_{n}");
    }
    for n in &names {
        s += &format!(",qd_{n}");
    }
    s += ",tip_x,tip_y,tip_z,tip_qx,tip_qy,tip_qz,tip_qw,w\n";
    for k in 0..=1000 {
        let t = k as f64 / 1000.0;
        let q: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect();
        forward_kinematics(&model, &mut kin, &q);
        let row: Vec<String> = std::iter::once(t)
            .chain(q.iter().copied())
            .chain(a.iter().zip(b).map(|(x, y)| y - x))
            .chain([kin.tip.pos.x, kin.tip.pos.y, kin.tip.pos.z, 0.0, 0.0, 0.0, 1.0, 0.5])
            .map(|v| v.to_string())
            .collect();
        s += &row.join(",");
        s.push('\n');
    }
    let p = dir.join(format!("{robot}.csv"));
    std::fs::write(&p, s).unwrap();
    p
}

fn plot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_plot_run")).args(args).output().unwrap()
}

fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", p.display());
    assert_eq!(&b[12..16], b"IHDR");
    (u32::from_be_bytes(b[16..20].try_into().unwrap()), u32::from_be_bytes(b[20..24].try_into().unwrap()))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("plot_run_test_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn planar_run_gives_every_figure_with_the_arm_at_each_instant() {
    let dir = tmp("planar");
    let csv = recording(&dir, "planar3r", &[0.35, 0.52, 0.35], &[0.8, -1.2, 0.0]);
    let out = dir.join("figs");
    let o = plot(&[
        csv.to_str().unwrap(),
        "--robot",
        "planar3r",
        "--obstacle",
        "0.5,1,-1,0",
        "--every",
        "0.25",
        "--title",
        "synthetic",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["arm", "measures", "joints", "error"] {
        let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{f}.svg");
        let (w, h) = png_size(&out.join(format!("{f}.png")));
        assert_eq!((w, h), if f == "arm" || f == "joints" { (900, 900) } else { (900, 500) }, "{f}.png");
    }
    let arm = std::fs::read_to_string(out.join("arm.svg")).unwrap();
    // Instants 0, 0.25, 0.5, 0.75, 1 s; each arm is base (= joint 1), joints 2 and 3, tip.
    assert_eq!(arm.matches("<circle").count(), 5 * 4, "joint markers");
    assert!(arm.contains("synthetic"), "title");
    // The obstacle rectangle is the only filled rectangle apart from the background.
    assert!(arm.matches("<rect").count() >= 2);
}

#[test]
fn spatial_run_is_drawn_as_two_projections() {
    let dir = tmp("spatial");
    let csv = recording(&dir, "vp6242", &[0.0, 0.3, 1.6, 0.0, 0.9, 0.0], &[0.5, 0.1, 1.2, 0.3, 0.4, 0.2]);
    let out = dir.join("figs");
    let o = plot(&[csv.to_str().unwrap(), "--robot", "vp6242", "--task", "pose", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["arm_xz", "arm_xy"] {
        assert_eq!(png_size(&out.join(format!("{f}.png"))), (900, 900));
        assert!(std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap().contains("<circle"));
    }
    assert!(!out.join("arm.svg").exists());
}

#[test]
fn bad_input_is_refused_with_the_cause() {
    let dir = tmp("bad");
    let csv = recording(&dir, "planar3r", &[0.0, 0.5, 0.5], &[0.1, 0.5, 0.5]);
    let out = dir.join("figs");
    let cases: [(Vec<&str>, &str); 4] = [
        (vec![csv.to_str().unwrap(), "--robot", "vp6242"], "no column 'q_joint4'"),
        (vec![csv.to_str().unwrap(), "--robot", "ur5"], "unknown robot"),
        (vec![csv.to_str().unwrap(), "--obstacle", "1,0.5,-1,0"], "--obstacle needs"),
        (vec![csv.to_str().unwrap(), "--font", "/nonexistent.ttf"], "font /nonexistent.ttf"),
    ];
    for (args, expect) in cases {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = plot(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
    }
    assert!(!out.join("arm.png").exists(), "nothing drawn on bad input");
}
