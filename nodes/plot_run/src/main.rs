//! plot_run: turns a recorded run (`send_goal --record FILE.csv`: t, q, q̇, tip pose, w) into
//! figures like the seeds', each as SVG and PNG in `--out`:
//! - `arm` (planar arms) or `arm_xz` and `arm_xy` (spatial arms, as projections): the arm drawn
//!   at regular instants with the tip path, the straight line start–goal, an optional obstacle
//!   rectangle (seed 000, figures 5.5–5.8) and the velocity ellipse at the tip (seed 001,
//!   figure 2.3; the shadow of the linear-velocity ellipsoid on the plane, scaled to be seen);
//! - `measures`: w, σmin and σmin/σmax of the task Jacobian over time;
//! - `joints`: each joint's angle and speed against its URDF limits;
//! - `error`: the tip's distance from the straight line and from the goal over time;
//! - with `--seed-figures` (no recording needed), seed 000's figure 5.2 (`seed_fig5_2`: the
//!   planar 2R's velocity and force ellipses) and figure 5.9 (`seed_fig5_9`: δ(w)).
//!
//!   plot_run run.csv --robot planar3r --task planar_position --obstacle 0.5,1,-1,0 --out figs/
//!   plot_run --seed-figures --out figs/

use std::path::{Path, PathBuf};

use clap::Parser;
use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::{
    planar_force_ellipse, projected_velocity_ellipse, Ellipse2, ManipulabilityWorkspace,
};
use manipulator_core::robots::ROBOTS;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;
use plotters::coord::Shift;
use plotters::prelude::*;

#[derive(Parser)]
#[command(about = "Figures (SVG and PNG) of a run recorded with send_goal --record")]
struct Cli {
    /// The CSV written by `send_goal --record` (optional with --seed-figures).
    recording: Option<PathBuf>,
    /// Also write seed 000's figures 5.2 (the 2R's velocity and force ellipses) and 5.9 (δ(w)).
    #[arg(long)]
    seed_figures: bool,
    /// The ellipse drawn at the tip in the arm figures: velocity (σi·Ui) or force (Ui/σi).
    #[arg(long, default_value = "velocity", value_parser = ["velocity", "force"])]
    ellipse: String,
    /// Embedded robot of the run: planar3r, vp6242, panda.
    #[arg(long, default_value = "planar3r")]
    robot: String,
    /// The run's URDF in place of the embedded robot's (a variant with other limits, such as
    /// robots/planar3r_limited.urdf), with the embedded robot's base and tip links.
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Task of the manipulability measures: pose, position, planar, planar_position, tool_axis.
    #[arg(long, default_value = "planar_position")]
    task: String,
    /// Obstacle rectangle xmin,xmax,ymin,ymax (m) in the drawing plane.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    obstacle: Option<Vec<f64>>,
    /// Seconds between two drawn arm configurations.
    #[arg(long, default_value_t = 0.1)]
    every: f64,
    /// Title over the arm figure.
    #[arg(long, default_value = "")]
    title: String,
    /// Folder for the figures (made if missing).
    #[arg(long, default_value = "figures")]
    out: PathBuf,
    /// TrueType font for the text of the figures.
    #[arg(long, default_value = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")]
    font: PathBuf,
}

/// Prints the error and exits 2; a closed stderr does not turn it into a panic (exit 101).
fn fail(msg: impl std::fmt::Display) -> ! {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "error: {msg}");
    std::process::exit(2)
}

/// One recorded run: time, joint positions and speeds, and the wrist sensor's force (base
/// frame; empty for a recording without the columns, NaN before the first reading).
struct Run {
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    force: Vec<[f64; 3]>,
}

fn read_run(path: &Path, model: &RobotModel) -> Result<Run, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let col = |name: &str| {
        head.iter().position(|c| *c == name).ok_or_else(|| {
            format!("{}: no column '{name}' (is it a send_goal recording of {}?)", path.display(), model.name)
        })
    };
    let ti = col("t")?;
    let qi: Vec<usize> = model.joints.iter().map(|j| col(&format!("q_{}", j.name))).collect::<Result<_, _>>()?;
    let qdi: Vec<usize> = model.joints.iter().map(|j| col(&format!("qd_{}", j.name))).collect::<Result<_, _>>()?;
    let fi: Option<Vec<usize>> = ["f_x", "f_y", "f_z"].iter().map(|c| col(c).ok()).collect();
    let mut run = Run { t: Vec::new(), q: Vec::new(), qd: Vec::new(), force: Vec::new() };
    for (k, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse::<f64>().map_err(|_| format!("line {}: '{x}' is not a number", k + 2)))
            .collect::<Result<_, _>>()?;
        if v.len() != head.len() {
            return Err(format!("line {}: {} values for {} columns", k + 2, v.len(), head.len()));
        }
        run.t.push(v[ti]);
        run.q.push(qi.iter().map(|&i| v[i]).collect());
        run.qd.push(qdi.iter().map(|&i| v[i]).collect());
        if let Some(fi) = &fi {
            run.force.push([v[fi[0]], v[fi[1]], v[fi[2]]]);
        }
    }
    if run.t.len() < 2 {
        return Err(format!("{}: fewer than two samples", path.display()));
    }
    Ok(run)
}

/// Draws with `$draw(&area)` into `$stem.svg` and `$stem.png`, both `$w` x `$h`.
macro_rules! svg_and_png {
    ($stem:expr, $w:expr, $h:expr, $draw:expr) => {{
        let stem: &Path = $stem;
        let svg = stem.with_extension("svg");
        let png = stem.with_extension("png");
        {
            let area = SVGBackend::new(&svg, ($w, $h)).into_drawing_area();
            $draw(&area).map_err(|e| format!("{}: {e}", svg.display()))?;
            area.present().map_err(|e| format!("{}: {e:?}", svg.display()))?;
        }
        {
            let area = BitMapBackend::new(&png, ($w, $h)).into_drawing_area();
            $draw(&area).map_err(|e| format!("{}: {e}", png.display()))?;
            area.present().map_err(|e| format!("{}: {e:?}", png.display()))?;
        }
        println!("wrote {} and {}", svg.display(), png.display());
    }};
}

type Drawn = Result<(), String>;

mod seed_figures;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Joint origins and tip of `q`, projected on base axes `plane`.
fn arm_points(model: &RobotModel, kin: &mut KinematicsData, q: &[f64], plane: [usize; 2]) -> Vec<(f64, f64)> {
    fk_and_jacobian(model, kin, q);
    let mut pts = vec![(0.0, 0.0)];
    pts.extend(kin.frames.iter().map(|f| (f.pos[plane[0]], f.pos[plane[1]])));
    pts.push((kin.tip.pos[plane[0]], kin.tip.pos[plane[1]]));
    // Coincident points (a joint at the base, a zero offset, a joint axis along the view) make
    // zero-length segments, which a thick polyline cannot orient: keep one of each.
    pts.dedup_by(|a, b| (a.0 - b.0).hypot(a.1 - b.1) < 1e-9);
    pts
}

const AXIS: [&str; 3] = ["x", "y", "z"];

fn draw_arm<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    model: &RobotModel,
    run: &Run,
    cli: &Cli,
    plane: [usize; 2],
) -> Drawn {
    area.fill(&WHITE).map_err(err)?;
    let mut kin = KinematicsData::new(model);
    let frames: Vec<usize> = {
        let mut idx = vec![0];
        let mut next = run.t[0] + cli.every;
        for (i, &t) in run.t.iter().enumerate() {
            if t >= next {
                idx.push(i);
                next += cli.every;
            }
        }
        if *idx.last().unwrap() != run.t.len() - 1 {
            idx.push(run.t.len() - 1);
        }
        idx
    };
    let arms: Vec<Vec<(f64, f64)>> = frames.iter().map(|&i| arm_points(model, &mut kin, &run.q[i], plane)).collect();
    let path: Vec<(f64, f64)> = run.q.iter().map(|q| *arm_points(model, &mut kin, q, plane).last().unwrap()).collect();
    // Ellipses: the largest semi-axis over the run drawn as 15 % of the view; a force ellipse
    // is not drawn where it is infinite (a singularity in the plane).
    let force = cli.ellipse == "force";
    let ellipses: Vec<Option<Ellipse2>> = frames
        .iter()
        .map(|&i| {
            fk_and_jacobian(model, &mut kin, &run.q[i]);
            if force {
                planar_force_ellipse(&kin, plane)
            } else {
                Some(projected_velocity_ellipse(&kin, plane))
            }
        })
        .collect();
    let mut pts: Vec<(f64, f64)> = arms.iter().flatten().copied().collect();
    if let Some(o) = &cli.obstacle {
        pts.extend([(o[0], o[2]), (o[1], o[3])]);
    }
    let bounds = |pts: &[(f64, f64)]| {
        let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        ((x1 - x0).max(y1 - y0) * 1.1 + 1e-6, 0.5 * (x0 + x1), 0.5 * (y0 + y1))
    };
    // The ellipse scale comes from the arm's extent; the view then also takes in every ellipse.
    let smax = ellipses.iter().flatten().map(|e| e.0[0]).fold(0.0, f64::max).max(1e-9);
    let escale = 0.15 * bounds(&pts).0 / smax;
    for (arm, (s, _)) in arms.iter().zip(&ellipses).filter_map(|(a, e)| Some((a, e.as_ref()?))) {
        let (tx, ty) = *arm.last().unwrap();
        let r = s[0] * escale;
        pts.extend([(tx - r, ty - r), (tx + r, ty + r)]);
    }
    let (span, cx, cy) = bounds(&pts);
    // The ellipse's semi-axes are σi in (m/s)/(rad/s); drawn × escale.
    let caption = format!("{}  [every {} s; tip {} ellipses × {:.3}]", cli.title, cli.every, cli.ellipse, escale);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d((cx - span / 2.0)..(cx + span / 2.0), (cy - span / 2.0)..(cy + span / 2.0))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(format!("{} (m)", AXIS[plane[0]]))
        .y_desc(format!("{} (m)", AXIS[plane[1]]))
        .draw()
        .map_err(err)?;
    if let Some(o) = &cli.obstacle {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(o[0], o[2]), (o[1], o[3])],
                RGBColor(200, 60, 60).mix(0.35).filled(),
            )))
            .map_err(err)?;
    }
    let (a, b) = (path[0], *path.last().unwrap());
    chart.draw_series(DashedLineSeries::new(vec![a, b], 6, 4, BLACK.stroke_width(1))).map_err(err)?;
    chart.draw_series(LineSeries::new(path.clone(), RGBColor(30, 120, 30).stroke_width(2))).map_err(err)?;
    let n = arms.len().max(2) as f64;
    for (k, (arm, ellipse)) in arms.iter().zip(&ellipses).enumerate() {
        // Early instants light, late ones dark.
        let shade = (200.0 * (1.0 - k as f64 / (n - 1.0))) as u8;
        let color = RGBColor(shade, shade, 255u8.saturating_sub(shade / 3));
        // One segment per link: a thick polyline folding back on itself (q2 near 180°) draws a
        // long miter spike at the join.
        chart
            .draw_series(arm.windows(2).map(|l| PathElement::new(vec![l[0], l[1]], color.stroke_width(2))))
            .map_err(err)?;
        chart.draw_series(arm.iter().map(|&p| Circle::new(p, 3, color.filled()))).map_err(err)?;
        let Some(e) = ellipse else { continue };
        let outline = ellipse_outline(*arm.last().unwrap(), e, escale, 72);
        chart.draw_series(LineSeries::new(outline, RGBColor(230, 140, 0).stroke_width(1))).map_err(err)?;
    }
    Ok(())
}

/// `points` + 1 points around ellipse `e` centred at `c`, its semi-axes × `scale`.
fn ellipse_outline(c: (f64, f64), e: &Ellipse2, scale: f64, points: usize) -> Vec<(f64, f64)> {
    let (s, d) = e;
    (0..=points)
        .map(|i| {
            let th = i as f64 * std::f64::consts::TAU / points as f64;
            let (u, v) = (s[0] * th.cos() * scale, s[1] * th.sin() * scale);
            (c.0 + u * d[0][0] + v * d[1][0], c.1 + u * d[0][1] + v * d[1][1])
        })
        .collect()
}

/// Draws `series` (name, values) against `t` in one chart of `area`, with optional dashed
/// horizontal limit lines.
fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    t: &[f64],
    series: &[(String, Vec<f64>)],
    limits: &[f64],
) -> Drawn {
    let finite = |v: &f64| v.is_finite();
    let all: Vec<f64> =
        series.iter().flat_map(|s| s.1.iter().copied()).chain(limits.iter().copied()).filter(finite).collect();
    let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let pad = 0.05 * (hi - lo).max(1e-9);
    let (t0, t1) = (t[0], *t.last().unwrap());
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart.configure_mesh().x_desc("t (s)").y_desc(y_desc).draw().map_err(err)?;
    for &l in limits.iter().filter(|l| l.is_finite()) {
        chart.draw_series(DashedLineSeries::new(vec![(t0, l), (t1, l)], 6, 4, RED.stroke_width(1))).map_err(err)?;
    }
    for (k, (name, v)) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                t.iter().copied().zip(v.iter().copied()).filter(|p| p.1.is_finite()),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
    }
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let font = std::fs::read(&cli.font).unwrap_or_else(|e| {
        fail(format!(
            "font {}: {e} (the figures' text needs a TrueType font; give one with --font)",
            cli.font.display()
        ))
    });
    if plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(font.into_boxed_slice())).is_err() {
        fail(format!("{} is not a TrueType/OpenType font", cli.font.display()));
    }
    let (_, urdf, base, tip) =
        ROBOTS.iter().find(|r| r.0 == cli.robot).unwrap_or_else(|| fail(format!("unknown robot '{}'", cli.robot)));
    let model = match &cli.urdf {
        Some(path) => RobotModel::from_urdf_file(path, base, tip),
        None => RobotModel::from_urdf_str(urdf, base, tip),
    }
    .unwrap_or_else(|e| fail(e));
    let kind = match cli.task.as_str() {
        "pose" => TaskKind::Pose,
        "position" => TaskKind::Position,
        "planar" => TaskKind::Planar,
        "planar_position" => TaskKind::PlanarPosition,
        "tool_axis" => TaskKind::ToolAxis,
        t => fail(format!("unknown task '{t}'")),
    };
    if cli.obstacle.as_ref().is_some_and(|o| o.len() != 4 || !(o[0] < o[1] && o[2] < o[3])) {
        fail("--obstacle needs xmin,xmax,ymin,ymax with xmin < xmax and ymin < ymax");
    }
    if !(cli.every.is_finite() && cli.every > 0.0) {
        fail("--every must be > 0");
    }
    if cli.recording.is_none() && !cli.seed_figures {
        fail("give a recording (send_goal --record FILE.csv) or --seed-figures");
    }
    let run = cli.recording.as_ref().map(|r| read_run(r, &model).unwrap_or_else(|e| fail(e)));
    std::fs::create_dir_all(&cli.out).unwrap_or_else(|e| fail(format!("{}: {e}", cli.out.display())));
    if let Some(run) = &run {
        if let Err(e) = figures(&cli, &model, TaskSpace::of_kind(kind), run) {
            fail(e);
        }
    }
    if cli.seed_figures {
        if let Err(e) = seed_figures::write(&cli.out) {
            fail(e);
        }
    }
}

fn figures(cli: &Cli, model: &RobotModel, task: TaskSpace, run: &Run) -> Result<(), String> {
    let planar = matches!(cli.robot.as_str(), "planar3r");
    let planes: Vec<(&str, [usize; 2])> =
        if planar { vec![("arm", [0, 1])] } else { vec![("arm_xz", [0, 2]), ("arm_xy", [0, 1])] };
    for (name, plane) in planes {
        svg_and_png!(&cli.out.join(name), 900, 900, |a: &DrawingArea<_, Shift>| draw_arm(a, model, run, cli, plane));
    }
    // Measures of the task Jacobian at every sample.
    let mut kin = KinematicsData::new(model);
    let mut ws = ManipulabilityWorkspace::new(model, task);
    let (mut w, mut smin, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let mut tip = Vec::new();
    for q in &run.q {
        fk_and_jacobian(model, &mut kin, q);
        ws.load_task_jacobian(&kin);
        let m = ws.measures();
        w.push(m.w);
        smin.push(m.sigma_min);
        ratio.push(m.sigma_ratio);
        tip.push(kin.tip.pos);
    }
    let measures = vec![("w".to_string(), w), ("σmin".to_string(), smin), ("σmin/σmax".to_string(), ratio)];
    svg_and_png!(&cli.out.join("measures"), 900, 500, |a: &DrawingArea<_, Shift>| -> Drawn {
        a.fill(&WHITE).map_err(err)?;
        draw_lines(a, "manipulability measures of the task Jacobian", "", &run.t, &measures, &[])
    });
    // Joints against their limits: positions above, speeds below.
    let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    let col = |rows: &[Vec<f64>], i: usize| rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
    let q_series: Vec<(String, Vec<f64>)> =
        names.iter().enumerate().map(|(i, n)| (format!("q {n}"), col(&run.q, i))).collect();
    let qd_series: Vec<(String, Vec<f64>)> =
        names.iter().enumerate().map(|(i, n)| (format!("dq/dt {n}"), col(&run.qd, i))).collect();
    let pos_limits: Vec<f64> = model.joints.iter().flat_map(|j| [j.lower, j.upper]).collect();
    let vel_limits: Vec<f64> = model.joints.iter().flat_map(|j| [-j.max_velocity, j.max_velocity]).collect();
    svg_and_png!(&cli.out.join("joints"), 900, 900, |a: &DrawingArea<_, Shift>| -> Drawn {
        a.fill(&WHITE).map_err(err)?;
        let halves = a.split_evenly((2, 1));
        draw_lines(&halves[0], "joint positions and their limits (dashed)", "rad", &run.t, &q_series, &pos_limits)?;
        draw_lines(&halves[1], "joint speeds and their limits (dashed)", "rad/s", &run.t, &qd_series, &vel_limits)
    });
    // Tip: distance from the straight line start–goal and from the goal.
    let (a, b) = (tip[0], *tip.last().unwrap());
    let d = b - a;
    let off_line: Vec<f64> = tip
        .iter()
        .map(|p| {
            let r = p - a;
            (r - d * (r.dot(&d) / d.norm_squared().max(1e-18)).clamp(0.0, 1.0)).norm() * 1e3
        })
        .collect();
    let to_goal: Vec<f64> = tip.iter().map(|p| (p - b).norm() * 1e3).collect();
    let err_series = vec![("off the straight line".to_string(), off_line), ("to the final point".to_string(), to_goal)];
    svg_and_png!(&cli.out.join("error"), 900, 500, |a: &DrawingArea<_, Shift>| -> Drawn {
        a.fill(&WHITE).map_err(err)?;
        draw_lines(a, "tip position error", "mm", &run.t, &err_series, &[])
    });
    // Force control (seed 000 §5.4): the sensed force, and the tip along each base axis — the
    // free axes follow their reference, the constrained one is held by the contact.
    if run.force.iter().any(|f| f.iter().any(|v| v.is_finite())) {
        let axis = |k: usize| run.force.iter().map(|f| f[k]).collect::<Vec<f64>>();
        let forces = vec![("F_x".to_string(), axis(0)), ("F_y".to_string(), axis(1)), ("F_z".to_string(), axis(2))];
        let p0 = tip[0];
        let along = |k: usize| tip.iter().map(|p| (p[k] - p0[k]) * 1e3).collect::<Vec<f64>>();
        let moved = vec![("x".to_string(), along(0)), ("y".to_string(), along(1)), ("z".to_string(), along(2))];
        svg_and_png!(&cli.out.join("force"), 900, 900, |a: &DrawingArea<_, Shift>| -> Drawn {
            a.fill(&WHITE).map_err(err)?;
            let halves = a.split_evenly((2, 1));
            let title = "wrist sensor: the world's force on the tool (base frame)";
            draw_lines(&halves[0], title, "N", &run.t, &forces, &[])?;
            draw_lines(&halves[1], "tip position from its start (base frame)", "mm", &run.t, &moved, &[])
        });
    }
    Ok(())
}
