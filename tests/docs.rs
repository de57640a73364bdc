//! docs/parameters.md's tables come from the nodes' declarations: every node prints its
//! declared parameters (`--list-parameters`: name, type, default, range, description), and the
//! block between the `parameters` markers must be exactly the tables made from that.
//! `UPDATE_DOCS=1 cargo test --release --test docs` rewrites the block; without it a
//! difference fails with the expected text. The tables cannot drift from the code unnoticed.

use suite_tests::{bin, domain, root};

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

/// The block of `doc` between `begin` and `end` must be `want`; `UPDATE_DOCS=1` rewrites it.
fn check_generated_block(doc: &str, begin: &str, end: &str, want: &str, from: &str) {
    let path = root().join(doc);
    let text = std::fs::read_to_string(&path).unwrap();
    let (Some(b), Some(e)) = (text.find(begin), text.find(end)) else {
        panic!("{doc} has no block between '{begin}' and '{end}'");
    };
    if &text[b..e + end.len()] == want {
        return;
    }
    if std::env::var_os("UPDATE_DOCS").is_some() {
        std::fs::write(&path, format!("{}{want}{}", &text[..b], &text[e + end.len()..])).unwrap();
        println!("{doc}: block rewritten from {from}");
    } else {
        panic!("{doc} differs from {from}; run UPDATE_DOCS=1 cargo test --release --test docs, or write:\n{want}");
    }
}

#[test]
fn the_parameter_tables_of_the_docs_are_the_declarations() {
    let want = tables();
    let rows = want
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| node") && !l.starts_with("| parameter"))
        .count();
    println!("{rows} parameter rows generated from the declarations of {} nodes", NODES.len());
    check_generated_block("docs/parameters.md", BEGIN, END, &want, "the declarations");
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

/// Every `send_goal ... --params-file FILE` command of the README and docs/ (issue 35 item 6):
/// the file exists and send_goal takes the command and the file without one warning. No suite
/// runs on the domain, so each ends with "nobody answers" (exit 3) after its --timeout.
#[test]
fn the_send_goal_commands_of_the_docs_run_without_warnings() {
    let mut commands = Vec::new();
    for (_, text) in documents() {
        for line in text.lines().filter(|l| l.contains("--params-file")) {
            if let Some(at) = line.find("send_goal ") {
                let cmd: Vec<String> =
                    line[at..].split('`').next().unwrap().split_whitespace().map(String::from).collect();
                commands.push(cmd);
            }
        }
    }
    assert!(commands.len() >= 4, "found {commands:?}");
    for cmd in &commands {
        let file = cmd.iter().skip_while(|a| *a != "--params-file").nth(1).expect("a file after --params-file");
        assert!(root().join(file).exists(), "{cmd:?}: no {file}");
        // A recording goes to the test's log folder, not into the repository.
        let record = suite_tests::log_dir().join("docs-command.csv").display().to_string();
        let cmd: Vec<String> = cmd
            .iter()
            .enumerate()
            .map(|(i, a)| if i > 0 && cmd[i - 1] == "--record" { record.clone() } else { a.clone() })
            .collect();
        let ros_args = cmd.iter().position(|a| a == "--ros-args").unwrap();
        let out = std::process::Command::new("timeout")
            .arg("60")
            .arg(bin("send_goal"))
            .args(&cmd[1..ros_args])
            .args(["--timeout", "0.5"])
            .args(&cmd[ros_args..])
            .current_dir(root())
            .env("ROS_DOMAIN_ID", domain::DOCS_PARAMETERS.to_string())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{cmd:?}: {err}");
        assert!(!err.contains("WARN") && !err.contains("ERROR"), "{cmd:?} warned: {err}");
    }
    println!("{} send_goal commands run without warnings", commands.len());
}

/// The README and docs/*.md, each with its text.
fn documents() -> Vec<(std::path::PathBuf, String)> {
    let mut docs = vec![root().join("README.md"), root().join("CHANGELOG.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            docs.push(p);
        }
    }
    docs.into_iter().map(|p| (p.clone(), std::fs::read_to_string(&p).unwrap())).collect()
}

/// Every file the documents' commands and links name exists: config/, robots/ and
/// launch_scripts/ paths, the release binaries they run (built by the test command first), and
/// relative Markdown links.
#[test]
fn what_the_docs_name_exists() {
    let (mut named, mut missing) = (0, Vec::new());
    for (doc, text) in documents() {
        let dir = doc.parent().unwrap().to_path_buf();
        for word in text.split(|c: char| c.is_whitespace() || "`()[],;'\"".contains(c)) {
            let word = word.trim_end_matches(['.', ':']);
            let path = if word.starts_with("./target/release/") {
                // A release binary of the workspace (tests/run.sh builds them all first).
                root().join(word)
            } else if ["config/", "robots/", "launch_scripts/"].iter().any(|p| word.starts_with(p))
                && word.contains('.')
                && !word.contains('*')
            {
                root().join(word)
            } else {
                continue;
            };
            named += 1;
            if !path.exists() {
                missing.push(format!("{}: {word}", doc.display()));
            }
        }
        // Relative links: [text](target), without a scheme.
        for part in text.split("](").skip(1) {
            let target = part.split(')').next().unwrap_or_default().split('#').next().unwrap_or_default();
            if target.is_empty() || target.contains("://") {
                continue;
            }
            named += 1;
            if !dir.join(target).exists() {
                missing.push(format!("{}: link {target}", doc.display()));
            }
        }
    }
    println!("{named} files, binaries and links named in the docs");
    assert!(named > 50, "only {named} names found");
    assert!(missing.is_empty(), "named in the docs but missing:\n{}", missing.join("\n"));
}

/// docs/design.md's tables of the seed examples as printed are what `seed_examples
/// --as-printed` prints (a deterministic library run), row for row.
#[test]
fn the_as_printed_tables_of_the_docs_are_the_library_run() {
    let out = std::process::Command::new(bin("seed_examples")).arg("--as-printed").output().unwrap();
    assert!(out.status.success());
    let design = std::fs::read_to_string(root().join("docs/design.md")).unwrap();
    let rows: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(rows.len(), 11, "two headers, two rules, seven rows: {rows:?}");
    let missing: Vec<&&str> = rows.iter().filter(|r| !design.contains(**r)).collect();
    assert!(missing.is_empty(), "docs/design.md lacks these rows of seed_examples --as-printed: {missing:#?}");
}

const QOS_BEGIN: &str = "<!-- qos: generated from the nodes' endpoints by tests/docs.rs -->";
const QOS_END: &str = "<!-- /qos -->";

/// Each node's topics as it creates them with the default parameters (`--list-topics`: it makes
/// its endpoints, prints them at the start of its loop and exits): (topic, type, write|read, QoS).
fn endpoints(node: &str) -> Vec<[String; 4]> {
    // A domain no other test uses: the nodes exist for a moment and must meet nobody.
    let out = std::process::Command::new(bin(node))
        .arg("--list-topics")
        .env("ROS_DOMAIN_ID", domain::DOCS_TOPICS.to_string())
        .output()
        .unwrap();
    assert!(out.status.success(), "{node} --list-topics: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<[String; 4]> = text
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert!(f.len() == 4 && (f[2] == "write" || f[2] == "read"), "{node}: {l:?}");
            std::array::from_fn(|i| f[i].to_string())
        })
        .collect();
    assert!(rows.len() >= 5, "{node} lists its topics: {text}");
    rows
}

/// One row per topic: its type, and each node that writes or reads it with the QoS it uses.
fn qos_table() -> String {
    let mut topics: std::collections::BTreeMap<(String, String), [Vec<String>; 2]> = Default::default();
    for node in NODES {
        for [topic, type_name, kind, qos] in endpoints(node) {
            let sides = topics.entry((topic, type_name)).or_default();
            sides[usize::from(kind == "read")].push(format!("{node}: {qos}"));
        }
    }
    let mut s = format!("{QOS_BEGIN}\n| topic | type | written by | read by |\n|---|---|---|---|\n");
    for ((topic, type_name), [w, r]) in &topics {
        s += &format!("| `{topic}` | {type_name} | {} | {} |\n", w.join("<br>"), r.join("<br>"));
    }
    s + QOS_END
}

#[test]
fn the_qos_table_of_the_docs_is_what_the_nodes_create() {
    let want = qos_table();
    println!("{} topics generated from the endpoints of {} nodes", want.lines().count() - 4, NODES.len());
    check_generated_block("docs/interfaces.md", QOS_BEGIN, QOS_END, &want, "the nodes' endpoints");
}
