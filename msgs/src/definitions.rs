//! The `.msg` text of every message the suite uses, for the schemas of a rosbag2 MCAP bag
//! (encoding `ros2msg`: the type's text, then each type it uses after a line of 80 `=` and a
//! `MSG: pkg/Type` line, as rosbag2_storage_mcap writes them). The standard types are written
//! from their ROS 2 Jazzy definitions (fields only, comments dropped); `tests/definitions.rs`
//! checks every one against the Rust mirror field by field. The suite's own come from `msg/`.

/// (`pkg/Type`, definition) of every type.
pub const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("std_msgs/Float64", "float64 data\n"),
    ("std_msgs/String", "string data\n"),
    ("std_msgs/MultiArrayDimension", "string label\nuint32 size\nuint32 stride\n"),
    ("std_msgs/MultiArrayLayout", "MultiArrayDimension[] dim\nuint32 data_offset\n"),
    ("std_msgs/Float64MultiArray", "MultiArrayLayout layout\nfloat64[] data\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/Pose", "Point position\nQuaternion orientation\n"),
    ("geometry_msgs/PoseStamped", "std_msgs/Header header\nPose pose\n"),
    ("geometry_msgs/Twist", "Vector3 linear\nVector3 angular\n"),
    ("geometry_msgs/Accel", "Vector3 linear\nVector3 angular\n"),
    ("geometry_msgs/Wrench", "Vector3 force\nVector3 torque\n"),
    ("geometry_msgs/WrenchStamped", "std_msgs/Header header\nWrench wrench\n"),
    (
        "sensor_msgs/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    ),
    ("manipulator_msgs/CartesianReference", include_str!("../msg/CartesianReference.msg")),
    ("manipulator_msgs/JointReference", include_str!("../msg/JointReference.msg")),
    ("manipulator_msgs/GoalStatus", include_str!("../msg/GoalStatus.msg")),
    ("manipulator_msgs/NodeStatus", include_str!("../msg/NodeStatus.msg")),
    ("manipulator_msgs/Goal", include_str!("../msg/Goal.msg")),
    ("manipulator_msgs/ForceGoal", include_str!("../msg/ForceGoal.msg")),
    ("manipulator_msgs/ForceStatus", include_str!("../msg/ForceStatus.msg")),
];

pub fn definition(name: &str) -> Option<&'static str> {
    DEFINITIONS.iter().find(|d| d.0 == name).map(|d| d.1)
}

/// The field types of a definition that are messages, as `pkg/Type` (a bare `Type` is of the
/// same package, `Header` is std_msgs').
pub fn dependencies(pkg: &str, text: &str) -> Vec<String> {
    const PRIMITIVES: [&str; 17] = [
        "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32",
        "float64", "string", "wstring", "time", "duration",
    ];
    let mut deps = Vec::new();
    for line in text.lines() {
        let mut words = line.split('#').next().unwrap_or("").split_whitespace();
        let (Some(ty), Some(field)) = (words.next(), words.next()) else { continue };
        let base = ty.split('[').next().unwrap_or(ty);
        // Constants (`uint8 OK=0`) and primitives need no definition.
        if field.contains('=') || PRIMITIVES.contains(&base) || base.starts_with("string<") {
            continue;
        }
        let full = if base.contains('/') {
            base.to_string()
        } else if base == "Header" {
            "std_msgs/Header".into()
        } else {
            format!("{pkg}/{base}")
        };
        if !deps.contains(&full) {
            deps.push(full);
        }
    }
    deps
}

/// The `ros2msg` schema of `name` (`pkg/Type`): its text and every type it uses, each once.
pub fn ros2msg_schema(name: &str) -> Result<String, String> {
    let mut out = definition(name).ok_or_else(|| format!("no definition of {name}"))?.to_string();
    let mut done = vec![name.to_string()];
    let mut todo = dependencies(name.split('/').next().unwrap_or(""), &out);
    while let Some(dep) = todo.pop() {
        if done.contains(&dep) {
            continue;
        }
        let text = definition(&dep).ok_or_else(|| format!("no definition of {dep} (used by {name})"))?;
        out += &format!("{}\nMSG: {dep}\n{text}", "=".repeat(80));
        todo.extend(dependencies(dep.split('/').next().unwrap_or(""), text));
        done.push(dep);
    }
    Ok(out)
}
