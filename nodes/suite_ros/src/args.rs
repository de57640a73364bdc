//! `--ros-args` handling: `--params-file F`, `-p name:=value`, `-r from:=to`, `-r __ns:=/ns`,
//! `-r __node:=name`, `--log-level L`, `--enclave E`; everything before `--ros-args` (or after `--`) is the
//! program's own arguments.

#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    pub params_files: Vec<String>,
    /// `-p name:=value`, value still in YAML syntax.
    pub params: Vec<(String, String)>,
    /// Topic remaps `from:=to`.
    pub remaps: Vec<(String, String)>,
    pub namespace: Option<String>,
    pub node_name: Option<String>,
    pub log_level: Option<String>,
    /// `--log-level name:=level`, as rcl takes it: `rustdds` (or `ros2_client`) for the DDS
    /// libraries' own messages, which are not shown otherwise; the node's name for its own.
    pub named_log_levels: Vec<(String, String)>,
    /// `--enclave /name`: the SROS2 enclave (see `crate::security`).
    pub enclave: Option<String>,
}

/// Splits `argv` (without the program name) into the program's arguments and the ROS ones.
pub fn split(argv: impl IntoIterator<Item = String>) -> Result<(Vec<String>, RosArgs), String> {
    let mut app = Vec::new();
    let mut ros = RosArgs::default();
    let mut it = argv.into_iter();
    let mut in_ros = false;
    while let Some(a) = it.next() {
        if a == "--ros-args" {
            in_ros = true;
            continue;
        }
        if !in_ros {
            app.push(a);
            continue;
        }
        let mut value = |flag: &str| it.next().ok_or_else(|| format!("--ros-args: {flag} needs a value"));
        match a.as_str() {
            "--" => in_ros = false,
            "--params-file" => ros.params_files.push(value("--params-file")?),
            "-p" | "--param" => {
                let v = value("-p")?;
                let (n, val) =
                    v.split_once(":=").ok_or_else(|| format!("--ros-args -p expects name:=value, got '{v}'"))?;
                ros.params.push((n.trim().to_string(), val.to_string()));
            }
            "-r" | "--remap" => {
                let v = value("-r")?;
                let (from, to) =
                    v.split_once(":=").ok_or_else(|| format!("--ros-args -r expects from:=to, got '{v}'"))?;
                match from {
                    "__ns" => ros.namespace = Some(to.to_string()),
                    "__node" | "__name" => ros.node_name = Some(to.to_string()),
                    _ => ros.remaps.push((from.to_string(), to.to_string())),
                }
            }
            "--log-level" => {
                let v = value("--log-level")?;
                match v.split_once(":=") {
                    Some((n, l)) => ros.named_log_levels.push((n.trim().to_string(), l.trim().to_string())),
                    None => ros.log_level = Some(v),
                }
            }
            "-e" | "--enclave" => ros.enclave = Some(value("--enclave")?),
            "--enable-rosout-logs" | "--disable-rosout-logs" | "--disable-stdout-logs" | "--enable-stdout-logs" => {}
            other => return Err(format!("--ros-args: unknown argument '{other}'")),
        }
    }
    Ok((app, ros))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_program_and_ros_arguments() {
        let argv = "--flag x --ros-args --params-file a.yaml -p rate_hz:=500 -r joint_states:=/robot/joint_states -r __ns:=/arm -r __node:=ctl --log-level debug"
            .split(' ')
            .map(String::from);
        let (app, ros) = split(argv).unwrap();
        assert_eq!(app, ["--flag", "x"]);
        assert_eq!(ros.params_files, ["a.yaml"]);
        assert_eq!(ros.params, [("rate_hz".to_string(), "500".to_string())]);
        assert_eq!(ros.remaps, [("joint_states".to_string(), "/robot/joint_states".to_string())]);
        assert_eq!(ros.namespace.as_deref(), Some("/arm"));
        assert_eq!(ros.node_name.as_deref(), Some("ctl"));
        assert_eq!(ros.log_level.as_deref(), Some("debug"));
        let (_, ros) = split(["--ros-args", "--log-level", "rustdds:=warn"].map(String::from)).unwrap();
        assert_eq!((ros.log_level, ros.named_log_levels), (None, vec![("rustdds".into(), "warn".into())]));
        let (_, ros) = split(["--ros-args", "--enclave", "/operator"].map(String::from)).unwrap();
        assert_eq!(ros.enclave.as_deref(), Some("/operator"));
        assert!(split(["--ros-args", "-e"].map(String::from)).unwrap_err().contains("--enclave needs a value"));
        assert!(split(["--ros-args".to_string(), "-p".to_string(), "x".to_string()])
            .unwrap_err()
            .contains("name:=value"));
        assert!(split(["--ros-args".to_string(), "--bogus".to_string()]).unwrap_err().contains("--bogus"));
    }
}
