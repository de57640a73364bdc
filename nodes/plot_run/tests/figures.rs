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
    // Where things are drawn: the pixel map of the chart (x_px = ax·x + bx, y_px = ay·y + by) fitted
    // to the 20 joint markers against the forward kinematics of the recording at 0, 0.25, …, 1 s;
    // every marker within 1.5 px of it (the SVG rounds to whole pixels), then the obstacle
    // rectangle and the tip path mapped back through it.
    let model = embedded("planar3r").unwrap();
    let mut kin = KinematicsData::new(&model);
    let (a, b) = ([0.35, 0.52, 0.35], [0.8, -1.2, 0.0]);
    let q_at = |t: f64| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect() };
    let mut world = Vec::new();
    for k in 0..5 {
        forward_kinematics(&model, &mut kin, &q_at(k as f64 * 0.25));
        world.push((0.0, 0.0));
        world.extend([&kin.frames[1].pos, &kin.frames[2].pos, &kin.tip.pos].map(|p| (p.x, p.y)));
    }
    let px: Vec<(f64, f64)> = attrs(&arm, "<circle", &["cx", "cy"]).into_iter().map(|v| (v[0], v[1])).collect();
    assert_eq!(px.len(), world.len());
    let fit = |w: &[f64], p: &[f64]| {
        let n = w.len() as f64;
        let (mw, mp) = (w.iter().sum::<f64>() / n, p.iter().sum::<f64>() / n);
        let sxy: f64 = w.iter().zip(p).map(|(x, y)| (x - mw) * (y - mp)).sum();
        let sxx: f64 = w.iter().map(|x| (x - mw).powi(2)).sum();
        let slope = sxy / sxx;
        (slope, mp - slope * mw)
    };
    let wx: Vec<f64> = world.iter().map(|w| w.0).collect();
    let wy: Vec<f64> = world.iter().map(|w| w.1).collect();
    let (ax, bx) = fit(&wx, &px.iter().map(|p| p.0).collect::<Vec<_>>());
    let (ay, by) = fit(&wy, &px.iter().map(|p| p.1).collect::<Vec<_>>());
    let worst =
        world.iter().zip(&px).map(|(w, p)| (ax * w.0 + bx - p.0).hypot(ay * w.1 + by - p.1)).fold(0.0, f64::max);
    println!("pixel map x = {ax:.2}·x + {bx:.1}, y = {ay:.2}·y + {by:.1}; joint markers within {worst:.2} px");
    assert!(ax > 0.0 && ay < 0.0 && (ax + ay).abs() < 0.02 * ax, "equal scales, y up: {ax} {ay}");
    assert!(worst < 1.5, "a joint marker is {worst} px from where its joint is");
    // The obstacle [0.5, 1] x [-1, 0] (the only translucent rectangle).
    let rects = attrs(&arm, "<rect", &["x", "y", "width", "height"]);
    let r = rects.iter().find(|r| r[0] > 0.0).expect("the obstacle rectangle");
    let (x0, x1) = ((r[0] - bx) / ax, (r[0] + r[2] - bx) / ax);
    let (y1, y0) = ((r[1] - by) / ay, (r[1] + r[3] - by) / ay);
    let tol = 1.5 / ax;
    println!("obstacle drawn at [{x0:.4}, {x1:.4}] x [{y0:.4}, {y1:.4}] (1.5 px = {tol:.4} m)");
    for (got, want) in [(x0, 0.5), (x1, 1.0), (y0, -1.0), (y1, 0.0)] {
        assert!((got - want).abs() < tol, "obstacle edge at {got}, not {want}");
    }
    // The tip path (the green line): every point within 1.5 px of the recorded tip path.
    let path = arm.split("stroke=\"#1E781E\"").nth(1).expect("the tip path").split("points=\"").nth(1).unwrap();
    let path = path.split('"').next().unwrap();
    let tips: Vec<(f64, f64)> = (0..=1000)
        .map(|k| {
            forward_kinematics(&model, &mut kin, &q_at(k as f64 / 1000.0));
            (kin.tip.pos.x, kin.tip.pos.y)
        })
        .collect();
    let mut far: f64 = 0.0;
    for pt in path.split_whitespace() {
        let (x, y) = pt.split_once(',').unwrap();
        let (x, y) = ((x.parse::<f64>().unwrap() - bx) / ax, (y.parse::<f64>().unwrap() - by) / ay);
        far = far.max(tips.iter().map(|t| (t.0 - x).hypot(t.1 - y)).fold(f64::INFINITY, f64::min));
    }
    println!("tip path within {:.2} px of the recorded tip", far * ax);
    assert!(far * ax < 1.5, "the drawn tip path is {} px off the recording", far * ax);
}

/// The numeric attributes `names` of every element starting with `tag` in `svg`.
fn attrs(svg: &str, tag: &str, names: &[&str]) -> Vec<Vec<f64>> {
    svg.split(tag)
        .skip(1)
        .map(|e| {
            let e = e.split('>').next().unwrap();
            names
                .iter()
                .map(|n| {
                    let v = e.split(&format!(" {n}=\"")).nth(1).unwrap_or_else(|| panic!("{tag} without {n}: {e}"));
                    v.split('"').next().unwrap().parse().unwrap()
                })
                .collect()
        })
        .collect()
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

#[test]
fn seed_figures_need_no_recording_and_draw_the_2r_ellipses_and_the_regularisation() {
    let dir = tmp("seed");
    let out = dir.join("figs");
    let o = plot(&["--seed-figures", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&out.join("seed_fig5_2.png")), (1500, 700));
    assert_eq!(png_size(&out.join("seed_fig5_9.png")), (700, 450));
    let fig = std::fs::read_to_string(out.join("seed_fig5_2.svg")).unwrap();
    // Five configurations, each with its velocity ellipse (row a) and its force ellipse (row b).
    assert_eq!(fig.matches("stroke=\"#E67800\"").count(), 10, "ellipse outlines");
    for w in ["w = 0.342", "w = 0.766", "w = 1.000"] {
        assert!(fig.contains(w), "{w} (L1·L2·|sin θ2| for θ2 = 20°, 50°, 90°)");
    }
    // δ(w): largest at w = 0, falling, and zero from w0 on (the last third of the axis).
    let fig = std::fs::read_to_string(out.join("seed_fig5_9.svg")).unwrap();
    let pts = polyline(&fig, "#283CC8", 0);
    assert!(pts.windows(2).all(|p| p[1].1 >= p[0].1), "δ must fall with w (pixel y grows downwards)");
    // The curve spans w/w0 from 0 to 1.5: w0 lies two thirds along it.
    let (x0, x1, zero) = (pts[0].0, pts.last().unwrap().0, pts.last().unwrap().1);
    let w0 = x0 + (x1 - x0) / 1.5;
    assert!(pts.iter().filter(|p| p.0 > w0 + 1.0).all(|p| p.1 == zero), "δ = 0 from w0 on");
    assert!(pts.iter().filter(|p| p.0 < w0 - 40.0).all(|p| p.1 < zero), "δ > 0 below w0");
}

#[test]
fn the_arm_figure_draws_the_force_ellipses_on_request() {
    let dir = tmp("force_ellipse");
    let csv = recording(&dir, "planar3r", &[0.35, 0.52, 0.35], &[0.8, -1.2, 0.0]);
    let out = dir.join("figs");
    let o = plot(&[csv.to_str().unwrap(), "--ellipse", "force", "--every", "0.25", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let arm = std::fs::read_to_string(out.join("arm.svg")).unwrap();
    assert!(arm.contains("tip force ellipses"), "caption");
    assert_eq!(arm.matches("stroke=\"#E68C00\"").count(), 5, "one force ellipse per drawn instant");
    // Dual to the velocity ellipse: its long axis lies along the velocity ellipse's short one.
    let o = plot(&[csv.to_str().unwrap(), "--every", "0.25", "--out", dir.join("velocity").to_str().unwrap()]);
    assert!(o.status.success());
    let velocity = std::fs::read_to_string(dir.join("velocity/arm.svg")).unwrap();
    for k in 0..5 {
        let (f, v) = (long_axis(&arm, k), long_axis(&velocity, k));
        let cos = (f.0 * v.0 + f.1 * v.1).abs();
        println!("instant {k}: force and velocity long axes at |cos| = {cos:.3}");
        assert!(cos < 0.05, "instant {k}: the force ellipse's long axis is not across the velocity one's");
    }
    let o = plot(&[csv.to_str().unwrap(), "--ellipse", "torque", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = plot(&["--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seed-figures"));
}

/// The unit long axis (in pixels) of the `k`-th ellipse outline of an arm figure, from the
/// covariance of its points.
fn long_axis(svg: &str, k: usize) -> (f64, f64) {
    let pts = polyline(svg, "#E68C00", k);
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in &pts {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (y - my);
        syy += (y - my) * (y - my);
    }
    let th = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (th.cos(), th.sin())
}

/// The points of the `k`-th polyline drawn with stroke `color` in `svg`.
fn polyline(svg: &str, color: &str, k: usize) -> Vec<(f64, f64)> {
    let line = svg.split(&format!("stroke=\"{color}\"")).nth(k + 1).expect("the polyline");
    line.split("points=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .split_whitespace()
        .map(|p| p.split_once(',').unwrap())
        .map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap()))
        .collect()
}

/// The numbers among the text elements of an SVG (the axes' tick labels).
fn numeric_labels(svg: &str) -> Vec<f64> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>')?.1.split("</text>").next()?.trim().parse().ok())
        .collect()
}

#[test]
fn a_urdf_given_replaces_the_embedded_robots_limits() {
    // robots/planar3r_limited.urdf: ±2.6 rad where the embedded planar 3R has ±2π, so the
    // joints figure's position axis spans ±2.6 plus its margin instead of ±6.3.
    let dir = tmp("urdf");
    let csv = recording(&dir, "planar3r", &[0.0, 0.5, 0.5], &[0.1, 0.5, 0.5]);
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/planar3r_limited.urdf");
    let top = |args: &[&str], out: &Path| {
        let o = plot(&[&[csv.to_str().unwrap(), "--out", out.to_str().unwrap()], args].concat());
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read_to_string(out.join("joints.svg")).unwrap();
        numeric_labels(&svg).into_iter().fold(f64::NEG_INFINITY, f64::max)
    };
    let (embedded, limited) = (top(&[], &dir.join("a")), top(&["--urdf", urdf.to_str().unwrap()], &dir.join("b")));
    assert!(embedded >= 6.0 && (2.5..6.0).contains(&limited), "largest tick label {embedded} against {limited}");
    let o = plot(&[csv.to_str().unwrap(), "--urdf", "/nonexistent.urdf", "--out", dir.join("c").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(2) && err.contains("/nonexistent.urdf"), "{err}");
}
