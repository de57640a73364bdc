//! The README's parameter tables come from the nodes' declarations: every node prints its
//! declared parameters (`--list-parameters`: name, type, default, range, description), and the
//! README's block between the `parameters` markers must be exactly the tables made from that.
//! `UPDATE_README=1 cargo test --release --test docs` rewrites the block; without it a
//! difference fails with the expected text. The tables cannot drift from the code unnoticed.

use suite_tests::{bin, root};

const NODES: [&str; 4] = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"];
const BEGIN: &str = "<!-- parameters: generated from the nodes' declarations by tests/docs.rs -->";
const END: &str = "<!-- /parameters -->";

/// (name, type, default, range, description, live or read-only) as the node declares them.
type Row = [String; 6];

fn listed(node: &str) -> Vec<Row> {
    let out = std::process::Command::new(bin(node)).arg("--list-parameters").output().unwrap();
    assert!(out.status.success(), "{node} --list-parameters: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.splitn(6, '\t').collect();
            assert_eq!(f.len(), 6, "{node}: a listing line has 6 fields: {l:?}");
            assert!(f[5] == "live" || f[5] == "read-only", "{node}: {l:?}");
            assert!(!f[4].is_empty(), "{node}: parameter '{}' has no description", f[0]);
            std::array::from_fn(|i| f[i].to_string())
        })
        .collect()
}

fn cells(r: &Row) -> String {
    let default = if r[2].is_empty() { "(empty)".to_string() } else { r[2].replace('|', "\\|") };
    let live = if r[5] == "live" { "yes" } else { "" };
    format!("`{}` | {} | {} | {} | {live} | {}", r[0], r[1], default, r[3], r[4].replace('|', "\\|"))
}

/// The generated block: the common parameters, then one table row per node parameter.
fn tables() -> String {
    let lists: Vec<(&str, Vec<Row>)> = NODES.iter().map(|n| (*n, listed(n))).collect();
    let common: Vec<Row> = lists[0].1.iter().filter(|r| lists.iter().all(|(_, l)| l.contains(r))).cloned().collect();
    assert!(common.len() >= 5, "the common parameters: {common:?}");
    let mut s = format!(
        "{BEGIN}\nCommon to every node:\n\n| parameter | type | default | range | live | meaning |\n|---|---|---|---|---|---|\n"
    );
    for r in &common {
        s += &format!("| {} |\n", cells(r));
    }
    // The drives: read by the three nodes that bound a motion, so that they derive the same limits.
    let drives: Vec<Row> = lists[0]
        .1
        .iter()
        .filter(|r| !common.contains(r) && lists[..3].iter().all(|(_, l)| l.contains(r)))
        .cloned()
        .collect();
    assert!(drives.len() >= 10, "the drive parameters: {drives:?}");
    s += "\nThe drives, read by joint_servo, kinematic_controller and trajectory_generator (under `/**` in a parameter file, so all three derive the same limits):\n\n| parameter | type | default | range | live | meaning |\n|---|---|---|---|---|---|\n";
    for r in &drives {
        s += &format!("| {} |\n", cells(r));
    }
    s += "\n| node | parameter | type | default | range | live | meaning |\n|---|---|---|---|---|---|---|\n";
    for (node, rows) in &lists {
        for (k, r) in rows.iter().filter(|r| !common.contains(r) && !drives.contains(r)).enumerate() {
            s += &format!("| {} | {} |\n", if k == 0 { node } else { "" }, cells(r));
        }
    }
    s + END
}

#[test]
fn readme_parameter_tables_are_the_declarations() {
    let path = root().join("README.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let want = tables();
    let (Some(b), Some(e)) = (text.find(BEGIN), text.find(END)) else {
        panic!("README.md has no block between '{BEGIN}' and '{END}'");
    };
    let have = &text[b..e + END.len()];
    let rows = want
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| node") && !l.starts_with("| parameter"))
        .count();
    println!("{rows} parameter rows generated from the declarations of {} nodes", NODES.len());
    if have != want {
        if std::env::var_os("UPDATE_README").is_some() {
            std::fs::write(&path, format!("{}{want}{}", &text[..b], &text[e + END.len()..])).unwrap();
            println!("README.md: parameter tables rewritten");
        } else {
            panic!("README.md's parameter tables differ from the declarations; run UPDATE_README=1 cargo test --release --test docs, or write:\n{want}");
        }
    }
}

#[test]
fn the_listing_is_the_same_whichever_plant_is_configured() {
    // A node declares a group it does not use in this configuration (the servo's ideal plant),
    // so a parameter file naming it must not be called unused: both plants are checked.
    for (node, args) in [("joint_servo", vec!["-p", "plant:=second_order"]), ("joint_servo", vec![])] {
        let out = std::process::Command::new(bin(node))
            .arg("--list-parameters")
            .arg("--ros-args")
            .args(&args)
            .output()
            .unwrap();
        assert!(out.status.success());
        let n = String::from_utf8_lossy(&out.stdout).lines().count();
        assert_eq!(n, listed(node).len(), "{node} {args:?} lists the same {n} declarations");
    }
}
