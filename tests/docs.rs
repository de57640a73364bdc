//! The README's parameter table against the code: every node prints the parameters it reads
//! with their types and defaults (`--list-parameters`); each must be documented in the README
//! for that node (or among the common ones) with its default, and the README may document no
//! parameter a node does not read. The table cannot drift from the code unnoticed.

use std::collections::{BTreeMap, BTreeSet};

use suite_tests::{bin, root};

const NODES: [&str; 4] = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"];

/// (name -> (type, default)) as the node reports them, run with `ros_args`.
fn listed(node: &str, ros_args: &[&str]) -> BTreeMap<String, (String, String)> {
    let out = std::process::Command::new(bin(node))
        .arg("--list-parameters")
        .arg("--ros-args")
        .args(ros_args)
        .output()
        .unwrap();
    assert!(out.status.success(), "{node} --list-parameters: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.splitn(3, '\t').collect();
            (f[0].to_string(), (f[1].to_string(), f.get(2).unwrap_or(&"").to_string()))
        })
        .collect()
}

fn backticked(s: &str) -> Vec<String> {
    s.split('`').skip(1).step_by(2).map(String::from).collect()
}

/// The README's Parameters section: the common names, and per node the rows (names, default text).
type NodeRows = BTreeMap<String, Vec<(Vec<String>, String)>>;

fn readme() -> (BTreeSet<String>, NodeRows) {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let section = text.split("\n## Parameters").nth(1).expect("a Parameters section").split("\n## ").next().unwrap();
    let common_par = section.split("\n\n").find(|p| p.contains("Common to every node")).expect("the common parameters");
    // In the common paragraph each item is "`name` (type, default; ...)" or "`a`, `b` (...)":
    // a name is a backticked word followed by " (" or by ", `".
    let pieces: Vec<&str> = common_par.split('`').collect();
    let common: BTreeSet<String> = (1..pieces.len())
        .step_by(2)
        .filter(|&i| pieces.get(i + 1).is_some_and(|next| next.trim_start().starts_with('(') || next.starts_with(", ")))
        .map(|i| pieces[i].to_string())
        .collect();
    let mut rows: BTreeMap<String, Vec<(Vec<String>, String)>> = BTreeMap::new();
    let mut node = String::new();
    for line in section.lines().filter(|l| l.starts_with('|') && !l.starts_with("|---") && !l.starts_with("| node")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if !cells[1].is_empty() {
            node = cells[1].to_string();
        }
        rows.entry(node.clone()).or_default().push((backticked(cells[2]), cells[4].to_string()));
    }
    (common, rows)
}

/// Whether `default` (as the node prints it) is stated in the README's default cell.
fn documented_default(ty: &str, default: &str, cell: &str) -> bool {
    match ty {
        "double" => {
            let want: f64 = default.parse().unwrap();
            cell.split(|c: char| c == ',' || c.is_whitespace() || c == '(' || c == ')')
                .filter_map(|t| t.parse::<f64>().ok())
                .any(|v| v == want)
        }
        "bool" | "string" => default.is_empty() || cell.contains(default),
        _ => true, // arrays: the README describes them in words (mid-range, [], ...)
    }
}

#[test]
fn readme_parameter_table_matches_what_the_nodes_read() {
    let (common, rows) = readme();
    let mut problems = Vec::new();
    for node in NODES {
        let mut params = listed(node, &[]);
        if node == "joint_servo" {
            // The ideal plant reads its own two parameters instead of the motor's.
            for (k, v) in listed(node, &["-p", "plant:=second_order"]) {
                params.entry(k).or_insert(v);
            }
        }
        let docs = rows.get(node).cloned().unwrap_or_default();
        let documented: BTreeSet<String> = docs.iter().flat_map(|r| r.0.iter().cloned()).collect();
        for (name, (ty, default)) in &params {
            if common.contains(name) {
                continue;
            }
            match docs.iter().find(|r| r.0.contains(name)) {
                None => {
                    problems.push(format!("{node}: parameter '{name}' ({ty}, default {default}) is not in the README"))
                }
                Some((_, cell)) if !documented_default(ty, default, cell) => {
                    problems.push(format!("{node}: '{name}' defaults to {default}, the README says '{cell}'"))
                }
                _ => {}
            }
        }
        for name in documented.iter().filter(|n| !params.contains_key(*n)) {
            problems.push(format!("{node}: the README documents '{name}', which the node does not read"));
        }
        println!(
            "{node}: {} parameters read, {} documented for it, {} common",
            params.len(),
            documented.len(),
            common.len()
        );
    }
    assert!(problems.is_empty(), "README parameter table out of date:\n{}", problems.join("\n"));
}
