//! The Rust mirrors must match the `.msg` files field by field, in order and type, because CDR
//! serialises fields in declaration order: a reordered or retyped field is a wire-format bug.
//! A small serde Serializer records what each Rust type writes; the test compares that with
//! the parsed `.msg` definition (constants skipped).

use manipulator_msgs::manipulator_msgs::*;
use serde::de;
use serde::ser::{self, Serialize};

#[derive(Debug)]
struct Done;
impl std::fmt::Display for Done {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("done")
    }
}
impl std::error::Error for Done {}
impl ser::Error for Done {
    fn custom<T: std::fmt::Display>(_: T) -> Self {
        Done
    }
}

/// Records the kind of one value: a primitive type name, `[]` for sequences, or a struct name.
#[derive(Default)]
struct Kind(String);

macro_rules! prim {
    ($($m:ident: $t:ty => $n:literal),*) => { $(fn $m(self, _: $t) -> Result<(), Done> { self.0.push_str($n); Ok(()) })* };
}

impl ser::Serializer for &mut Kind {
    type Ok = ();
    type Error = Done;
    type SerializeSeq = Self;
    type SerializeTuple = ser::Impossible<(), Done>;
    type SerializeTupleStruct = ser::Impossible<(), Done>;
    type SerializeTupleVariant = ser::Impossible<(), Done>;
    type SerializeMap = ser::Impossible<(), Done>;
    type SerializeStruct = ser::Impossible<(), Done>;
    type SerializeStructVariant = ser::Impossible<(), Done>;
    prim!(serialize_bool: bool => "bool", serialize_i8: i8 => "int8", serialize_i16: i16 => "int16", serialize_i32: i32 => "int32", serialize_i64: i64 => "int64",
          serialize_u8: u8 => "uint8", serialize_u16: u16 => "uint16", serialize_u32: u32 => "uint32", serialize_u64: u64 => "uint64",
          serialize_f32: f32 => "float32", serialize_f64: f64 => "float64", serialize_char: char => "char", serialize_str: &str => "string", serialize_bytes: &[u8] => "uint8[]");
    fn serialize_none(self) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_unit(self) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, _: &T) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Done> {
        // The element's kind, then `[]` (`float64[]`, `MultiArrayDimension[]`): the messages
        // are built with one element in every sequence (see `One`).
        Ok(self)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Done> {
        Err(Done)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, Done> {
        Err(Done)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Done> {
        Err(Done)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Done> {
        Err(Done)
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<Self::SerializeStruct, Done> {
        self.0.push_str(name);
        Err(Done)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Done> {
        Err(Done)
    }
}

impl ser::SerializeSeq for &mut Kind {
    type Ok = ();
    type Error = Done;
    fn serialize_element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), Done> {
        if !self.0.ends_with("[]") {
            let mut k = Kind::default();
            let _ = value.serialize(&mut k);
            self.0.push_str(&k.0);
            self.0.push_str("[]");
        }
        Ok(())
    }
    fn end(self) -> Result<(), Done> {
        if !self.0.ends_with("[]") {
            self.0.push_str("?[]"); // an empty sequence: its element type is unknown
        }
        Ok(())
    }
}

/// A serde Deserializer that builds any message with one element in every sequence, so that
/// the element types show when it is serialised.
struct One;

impl<'de> de::Deserializer<'de> for One {
    type Error = de::value::Error;
    fn deserialize_any<V: de::Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("One needs a typed request"))
    }
    fn deserialize_bool<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_bool(false)
    }
    fn deserialize_f64<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_f64(1.0)
    }
    fn deserialize_f32<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_f32(1.0)
    }
    fn deserialize_string<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_string("s".into())
    }
    fn deserialize_str<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_string("s".into())
    }
    fn deserialize_seq<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_seq(Elements(1))
    }
    fn deserialize_struct<V: de::Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, Self::Error> {
        v.visit_seq(Elements(fields.len()))
    }
    fn deserialize_i8<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_i8(1)
    }
    fn deserialize_i16<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_i16(1)
    }
    fn deserialize_i32<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_i32(1)
    }
    fn deserialize_i64<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_i64(1)
    }
    fn deserialize_u8<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_u8(1)
    }
    fn deserialize_u16<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_u16(1)
    }
    fn deserialize_u32<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_u32(1)
    }
    fn deserialize_u64<V: de::Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        v.visit_u64(1)
    }
    serde::forward_to_deserialize_any! {
        i128 u128 char bytes byte_buf option unit unit_struct newtype_struct tuple
        tuple_struct map enum identifier ignored_any
    }
}

/// `n` values, each built by [`One`].
struct Elements(usize);

impl<'de> de::SeqAccess<'de> for Elements {
    type Error = de::value::Error;
    fn next_element_seed<T: de::DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>, Self::Error> {
        if self.0 == 0 {
            return Ok(None);
        }
        self.0 -= 1;
        seed.deserialize(One).map(Some)
    }
}

/// Records the top-level fields of a struct: (name, kind).
#[derive(Default)]
struct Fields(Vec<(String, String)>);

impl ser::SerializeStruct for &mut Fields {
    type Ok = ();
    type Error = Done;
    fn serialize_field<T: ?Sized + Serialize>(&mut self, key: &'static str, value: &T) -> Result<(), Done> {
        let mut k = Kind::default();
        let _ = value.serialize(&mut k);
        self.0.push((key.to_string(), k.0));
        Ok(())
    }
    fn end(self) -> Result<(), Done> {
        Ok(())
    }
}

struct Top<'a>(&'a mut Fields);

impl<'a> ser::Serializer for Top<'a> {
    type Ok = ();
    type Error = Done;
    type SerializeSeq = ser::Impossible<(), Done>;
    type SerializeTuple = ser::Impossible<(), Done>;
    type SerializeTupleStruct = ser::Impossible<(), Done>;
    type SerializeTupleVariant = ser::Impossible<(), Done>;
    type SerializeMap = ser::Impossible<(), Done>;
    type SerializeStruct = &'a mut Fields;
    type SerializeStructVariant = ser::Impossible<(), Done>;
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<&'a mut Fields, Done> {
        Ok(self.0)
    }
    fn serialize_bool(self, _: bool) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_i8(self, _: i8) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_i16(self, _: i16) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_i32(self, _: i32) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_i64(self, _: i64) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_u8(self, _: u8) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_u16(self, _: u16) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_u32(self, _: u32) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_u64(self, _: u64) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_f32(self, _: f32) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_f64(self, _: f64) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_char(self, _: char) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_str(self, _: &str) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_none(self) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_unit(self) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, _: &T) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), Done> {
        Err(Done)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Done> {
        Err(Done)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, Done> {
        Err(Done)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, Done> {
        Err(Done)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Done> {
        Err(Done)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Done> {
        Err(Done)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Done> {
        Err(Done)
    }
}

fn rust_fields<T: Serialize + for<'de> serde::Deserialize<'de>>() -> Vec<(String, String)> {
    let mut f = Fields::default();
    let one = T::deserialize(One).expect("built by One");
    one.serialize(Top(&mut f)).expect("a struct");
    f.0
}

/// (name, kind) of each field of a .msg file: `pkg/Type x` gives kind `Type`, `float64[] x`
/// gives `float64[]` (`pkg/Type[]` gives `Type[]`), primitives their own name; constants
/// (`TYPE NAME=value`) are skipped.
fn msg_fields(file: &str) -> Vec<(String, String)> {
    let path = format!("{}/msg/{file}", env!("CARGO_MANIFEST_DIR"));
    text_fields(&std::fs::read_to_string(&path).unwrap())
}

fn text_fields(text: &str) -> Vec<(String, String)> {
    text.lines()
        .map(|l| l.split('#').next().unwrap().trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .map(|l| {
            let mut it = l.split_whitespace();
            let (ty, name) = (it.next().unwrap(), it.next().unwrap());
            let kind = ty.rsplit('/').next().unwrap().to_string();
            (name.to_string(), kind)
        })
        .collect()
}

#[test]
fn rust_types_mirror_the_msg_files() {
    let e_path = |name: &str| format!("{}/msg/{name}", env!("CARGO_MANIFEST_DIR"));
    let cases: Vec<(&str, Vec<(String, String)>)> = vec![
        ("CartesianReference.msg", rust_fields::<CartesianReference>()),
        ("JointReference.msg", rust_fields::<JointReference>()),
        ("GoalStatus.msg", rust_fields::<GoalStatus>()),
        ("NodeStatus.msg", rust_fields::<NodeStatus>()),
        ("Goal.msg", rust_fields::<Goal>()),
        ("ForceGoal.msg", rust_fields::<ForceGoal>()),
        ("ForceStatus.msg", rust_fields::<ForceStatus>()),
    ];
    for (file, rust) in cases {
        let msg = msg_fields(file);
        assert_eq!(rust, msg, "{file}: Rust fields (left) differ from the .msg (right)");
    }
    // Every .msg in the folder is covered, and CMakeLists.txt lists every one.
    let dir = format!("{}/msg", env!("CARGO_MANIFEST_DIR"));
    let cmake = std::fs::read_to_string(format!("{}/CMakeLists.txt", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(cmake.contains(&format!("\"msg/{name}\"")), "CMakeLists.txt does not generate {name}");
        // rosidl copies comments into C comments of the generated headers: a `*/` there ends
        // the comment and the package no longer compiles (issue 16 found it in JointReference).
        let text = std::fs::read_to_string(e_path(&name)).unwrap();
        assert!(
            !text.contains("*/") && !text.contains("/*"),
            "{name}: a comment with */ or /* breaks rosidl's C headers"
        );
        n += 1;
    }
    assert_eq!(n, 7);
}

#[test]
fn rust_types_mirror_the_action_file() {
    let path = format!("{}/action/MoveTo.action", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let parts: Vec<&str> = text.split("\n---\n").collect();
    assert_eq!(parts.len(), 3, "goal, result and feedback separated by ---");
    assert_eq!(rust_fields::<MoveToGoal>(), text_fields(parts[0]), "MoveTo goal");
    assert_eq!(rust_fields::<MoveToResult>(), text_fields(parts[1]), "MoveTo result");
    assert_eq!(rust_fields::<MoveToFeedback>(), text_fields(parts[2]), "MoveTo feedback");
    for (name, v) in
        [("POSE", MoveToGoal::POSE), ("JOINTS", MoveToGoal::JOINTS), ("POSE_JOINT_SPACE", MoveToGoal::POSE_JOINT_SPACE)]
    {
        assert!(parts[0].contains(&format!("uint8 {name}={v}\n")), "MoveTo goal {name}");
    }
    for (name, v) in [
        ("REACHED", MoveToResult::REACHED),
        ("ABORTED", MoveToResult::ABORTED),
        ("REJECTED", MoveToResult::REJECTED),
        ("CANCELED", MoveToResult::CANCELED),
    ] {
        assert!(parts[1].contains(&format!("uint8 {name}={v}\n")), "MoveTo result {name}");
        // The outcome codes are goal_status's states.
        assert_eq!(GoalStatus::state_name(v), name.to_lowercase());
    }
    let cmake = std::fs::read_to_string(format!("{}/CMakeLists.txt", env!("CARGO_MANIFEST_DIR"))).unwrap();
    assert!(cmake.contains("\"action/MoveTo.action\""), "CMakeLists.txt does not generate MoveTo");
    assert!(
        !text.contains("*/") && !text.contains("/*"),
        "MoveTo.action: a comment with */ or /* breaks rosidl's C headers"
    );
}

#[test]
fn constants_match_the_msg_files() {
    let text = std::fs::read_to_string(format!("{}/msg/GoalStatus.msg", env!("CARGO_MANIFEST_DIR"))).unwrap();
    for (name, v) in [
        ("ACCEPTED", GoalStatus::ACCEPTED),
        ("EXECUTING", GoalStatus::EXECUTING),
        ("REACHED", GoalStatus::REACHED),
        ("ABORTED", GoalStatus::ABORTED),
        ("REJECTED", GoalStatus::REJECTED),
        ("CANCELED", GoalStatus::CANCELED),
    ] {
        assert!(text.contains(&format!("uint8 {name}={v}")), "GoalStatus.{name}");
    }
    let text = std::fs::read_to_string(format!("{}/msg/NodeStatus.msg", env!("CARGO_MANIFEST_DIR"))).unwrap();
    for (name, v) in [
        ("OK", NodeStatus::OK),
        ("NEAR_SINGULARITY", NodeStatus::NEAR_SINGULARITY),
        ("VELOCITY_LIMITED", NodeStatus::VELOCITY_LIMITED),
        ("JOINT_LIMIT", NodeStatus::JOINT_LIMIT),
        ("STALE_INPUT", NodeStatus::STALE_INPUT),
        ("FAULT", NodeStatus::FAULT),
    ] {
        assert!(text.contains(&format!("uint8 {name}={v}")), "NodeStatus.{name}");
    }
    let text = std::fs::read_to_string(format!("{}/msg/ForceGoal.msg", env!("CARGO_MANIFEST_DIR"))).unwrap();
    for (name, v) in [("PRESS", ForceGoal::PRESS), ("RELEASE", ForceGoal::RELEASE)] {
        assert!(text.contains(&format!("uint8 {name}={v}")), "ForceGoal.{name}");
    }
    let text = std::fs::read_to_string(format!("{}/msg/ForceStatus.msg", env!("CARGO_MANIFEST_DIR"))).unwrap();
    for (name, v) in [
        ("SEEKING", ForceStatus::SEEKING),
        ("IN_CONTACT", ForceStatus::IN_CONTACT),
        ("RELEASED", ForceStatus::RELEASED),
        ("ABORTED", ForceStatus::ABORTED),
        ("REJECTED", ForceStatus::REJECTED),
    ] {
        assert!(text.contains(&format!("uint8 {name}={v}")), "ForceStatus.{name}");
    }
}

#[test]
fn bag_schemas_mirror_the_rust_types_and_carry_every_dependency() {
    use manipulator_msgs::definitions::{dependencies, ros2msg_schema, DEFINITIONS};
    use manipulator_msgs::{builtin_interfaces as bi, geometry_msgs as gm, sensor_msgs as sm, std_msgs as st};
    let rust: Vec<(&str, Vec<(String, String)>)> = vec![
        ("builtin_interfaces/Time", rust_fields::<bi::Time>()),
        ("builtin_interfaces/Duration", rust_fields::<bi::Duration>()),
        ("std_msgs/Header", rust_fields::<st::Header>()),
        ("std_msgs/Float64", rust_fields::<st::Float64>()),
        ("std_msgs/String", rust_fields::<st::StringMsg>()),
        ("std_msgs/MultiArrayDimension", rust_fields::<st::MultiArrayDimension>()),
        ("std_msgs/MultiArrayLayout", rust_fields::<st::MultiArrayLayout>()),
        ("std_msgs/Float64MultiArray", rust_fields::<st::Float64MultiArray>()),
        ("geometry_msgs/Point", rust_fields::<gm::Point>()),
        ("geometry_msgs/Vector3", rust_fields::<gm::Vector3>()),
        ("geometry_msgs/Quaternion", rust_fields::<gm::Quaternion>()),
        ("geometry_msgs/Pose", rust_fields::<gm::Pose>()),
        ("geometry_msgs/PoseStamped", rust_fields::<gm::PoseStamped>()),
        ("geometry_msgs/Twist", rust_fields::<gm::Twist>()),
        ("geometry_msgs/Accel", rust_fields::<gm::Accel>()),
        ("geometry_msgs/Wrench", rust_fields::<gm::Wrench>()),
        ("geometry_msgs/WrenchStamped", rust_fields::<gm::WrenchStamped>()),
        ("sensor_msgs/JointState", rust_fields::<sm::JointState>()),
        ("manipulator_msgs/CartesianReference", rust_fields::<CartesianReference>()),
        ("manipulator_msgs/JointReference", rust_fields::<JointReference>()),
        ("manipulator_msgs/GoalStatus", rust_fields::<GoalStatus>()),
        ("manipulator_msgs/NodeStatus", rust_fields::<NodeStatus>()),
        ("manipulator_msgs/Goal", rust_fields::<Goal>()),
        ("manipulator_msgs/ForceGoal", rust_fields::<ForceGoal>()),
        ("manipulator_msgs/ForceStatus", rust_fields::<ForceStatus>()),
    ];
    assert_eq!(rust.len(), DEFINITIONS.len(), "every definition has its Rust mirror checked");
    for (name, fields) in rust {
        let text = manipulator_msgs::definitions::definition(name).unwrap();
        assert_eq!(fields, text_fields(text), "{name}: Rust fields (left) differ from the definition (right)");
        // The schema holds every type used, transitively, each once.
        let schema = ros2msg_schema(name).unwrap();
        for dep in dependencies(name.split('/').next().unwrap(), text) {
            assert_eq!(schema.matches(&format!("MSG: {dep}\n")).count(), 1, "{name}: {dep}");
        }
    }
    let js = ros2msg_schema("sensor_msgs/JointState").unwrap();
    assert_eq!(js.matches(&"=".repeat(80)).count(), 2, "JointState uses Header, which uses Time:\n{js}");
    assert!(ros2msg_schema("foo_msgs/Bar").is_err());
}
