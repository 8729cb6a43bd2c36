//! ROS 2 type description hashes (REP-2011, `RIHS01_<sha256>`), as Jazzy's rosbag2 stores
//! them per topic in `type_description_hash` and in the MCAP channel's `topic_type_hash`.
//!
//! The hash is the SHA-256 of a JSON text of the type description: the type's fields (name;
//! type id, capacity, string capacity, nested type name) and the same for every type it
//! references, transitively, sorted by name. Constants, comments and default values do not
//! enter it. The JSON is what Python's `json.dumps(..., separators=(', ', ': '))` writes
//! (`rosidl_generator_type_description`); field type ids are those of
//! `type_description_interfaces/msg/FieldType`. The descriptions are built from the `.msg`
//! texts of [`RosMessage`], so a type's hash follows its definition.

use crate::msgs::RosMessage;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};

/// A `.msg` text this module cannot describe (names the type and the line).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("type description of {type_name}: {detail}")]
pub struct TypeHashError {
    pub type_name: String,
    pub detail: String,
}

/// One field of a type description.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Field {
    name: String,
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

/// The REP-2011 hash (`RIHS01_` + 64 hex digits) of message type `T`.
pub fn type_hash<T: RosMessage>() -> Result<String, TypeHashError> {
    hash_of(T::TYPE_NAME, T::MSG_TEXT, &T::dependencies())
}

/// The hash of `type_name` defined by `text`, whose nested types are defined in `deps`
/// (`(package/msg/Type, .msg text)`, at least every type referenced, transitively).
pub fn hash_of(
    type_name: &str,
    text: &str,
    deps: &[(&str, &str)],
) -> Result<String, TypeHashError> {
    let json = description_json(type_name, text, deps)?;
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

/// The hashed JSON text (no default values) of the type description.
pub fn description_json(
    type_name: &str,
    text: &str,
    deps: &[(&str, &str)],
) -> Result<String, TypeHashError> {
    let mut parsed: BTreeMap<String, Vec<Field>> = BTreeMap::new();
    let root = parse_msg(type_name, text)?;
    let mut queue: Vec<String> = nested_names(&root);
    let mut referenced = BTreeSet::new();
    while let Some(name) = queue.pop() {
        if !referenced.insert(name.clone()) {
            continue;
        }
        let Some((_, dep_text)) = deps.iter().find(|(n, _)| *n == name) else {
            return Err(TypeHashError {
                type_name: type_name.to_string(),
                detail: format!("referenced type {name} has no definition"),
            });
        };
        let fields = parse_msg(&name, dep_text)?;
        queue.extend(nested_names(&fields));
        parsed.insert(name, fields);
    }
    let referenced: Vec<String> = parsed
        .iter()
        .map(|(name, fields)| individual_json(name, fields))
        .collect();
    Ok(format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        individual_json(type_name, &root),
        referenced.join(", ")
    ))
}

fn nested_names(fields: &[Field]) -> Vec<String> {
    fields
        .iter()
        .filter(|f| !f.nested_type_name.is_empty())
        .map(|f| f.nested_type_name.clone())
        .collect()
}

fn json_str(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

fn individual_json(type_name: &str, fields: &[Field]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \
                 \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_str(&f.name),
                f.type_id,
                f.capacity,
                f.string_capacity,
                json_str(&f.nested_type_name)
            )
        })
        .collect();
    format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_str(type_name),
        fields.join(", ")
    )
}

/// FieldType ids of the basic types (`.msg` names; `char` is uint8, `byte` is octet).
fn basic_type_id(name: &str) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// The fields of a `.msg` text (constants and comments skipped).
fn parse_msg(type_name: &str, text: &str) -> Result<Vec<Field>, TypeHashError> {
    let package = type_name.split('/').next().unwrap_or("");
    let mut fields = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let err = |detail: String| TypeHashError {
            type_name: type_name.to_string(),
            detail: format!("line {}: {detail}: '{}'", i + 1, raw.trim()),
        };
        let (ty, rest) = line
            .split_once(char::is_whitespace)
            .ok_or_else(|| err("a type without a name".into()))?;
        let rest = rest.trim_start();
        let name_end = rest
            .find(|c: char| c.is_whitespace() || c == '=')
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_end);
        if after.trim_start().starts_with('=') {
            continue; // a constant
        }
        if name.is_empty() {
            return Err(err("no field name".into()));
        }
        fields.push(parse_field(name, ty, package).map_err(err)?);
    }
    if fields.is_empty() {
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        });
    }
    Ok(fields)
}

/// The text before a `#` that is not inside a quoted default value.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '#') => return &line[..i],
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            _ => {}
        }
    }
    line
}

fn parse_number(s: &str, what: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("{what} '{s}' is not a size"))
}

fn parse_field(name: &str, ty: &str, package: &str) -> Result<Field, String> {
    // Array suffix: [] unbounded sequence, [N] array, [<=N] bounded sequence.
    let (base, offset, capacity) = match ty.split_once('[') {
        None => (ty, 0u8, 0u64),
        Some((base, suffix)) => {
            let inner = suffix
                .strip_suffix(']')
                .ok_or_else(|| "unclosed array bracket".to_string())?;
            if inner.is_empty() {
                (base, 144, 0)
            } else if let Some(bound) = inner.strip_prefix("<=") {
                (base, 96, parse_number(bound, "sequence bound")?)
            } else {
                (base, 48, parse_number(inner, "array size")?)
            }
        }
    };
    let (base, string_capacity, bounded_string) = match base.split_once("<=") {
        Some((s, bound)) if s == "string" || s == "wstring" => {
            (s, parse_number(bound, "string bound")?, true)
        }
        _ => (base, 0, false),
    };
    let (basic, nested_type_name) = match basic_type_id(base) {
        Some(id) if bounded_string => (id + 4, String::new()), // 21 / 22
        Some(id) => (id, String::new()),
        None => (1, nested_name(base, package)?),
    };
    Ok(Field {
        name: name.to_string(),
        type_id: basic + offset,
        capacity,
        string_capacity,
        nested_type_name,
    })
}

/// `pkg/Type` or `pkg/msg/Type` -> `pkg/msg/Type`; a bare `Type` is of the same package
/// (`Header` alone is `std_msgs/msg/Header`).
fn nested_name(base: &str, package: &str) -> Result<String, String> {
    let valid = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    let parts: Vec<&str> = base.split('/').collect();
    match parts.as_slice() {
        ["Header"] => Ok("std_msgs/msg/Header".into()),
        [ty] if valid(ty) => Ok(format!("{package}/msg/{ty}")),
        [pkg, ty] | [pkg, "msg", ty] if valid(pkg) && valid(ty) => Ok(format!("{pkg}/msg/{ty}")),
        _ => Err(format!("unknown field type '{base}'")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, JointState, Time};

    #[test]
    fn joint_state_hash_is_the_published_one() {
        // From sensor_msgs/msg/JointState.json of the Jazzy packages (rosidl generated).
        assert_eq!(
            type_hash::<JointState>().expect("hash"),
            "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        assert_eq!(
            type_hash::<Header>().expect("hash"),
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
        );
        assert_eq!(
            type_hash::<Time>().expect("hash"),
            "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
        );
    }

    #[test]
    fn field_kinds_map_to_field_type_ids() {
        let text = "# comment\nint32 A=5\nstring B = 'x#y'\nuint8[] data\nfloat64[3] v 1.0\n\
                    string<=8 s \"a#\" # tail\nint16[<=4] b\nbyte level\nchar c\nFoo[] foos\n\
                    other_pkg/Bar bar\nwstring<=2[<=3] w\n";
        let f = parse_msg("p/msg/T", text).expect("parse");
        let ids: Vec<(u8, u64, u64)> = f
            .iter()
            .map(|f| (f.type_id, f.capacity, f.string_capacity))
            .collect();
        assert_eq!(
            ids,
            vec![
                (147, 0, 0),
                (59, 3, 0),
                (21, 0, 8),
                (100, 4, 0),
                (16, 0, 0),
                (3, 0, 0),
                (145, 0, 0),
                (1, 0, 0),
                (118, 3, 2),
            ]
        );
        assert_eq!(f[6].nested_type_name, "p/msg/Foo");
        assert_eq!(f[7].nested_type_name, "other_pkg/msg/Bar");
        assert_eq!(parse_msg("p/msg/E", "int8 X=1\n").expect("e")[0].type_id, 3);
    }

    #[test]
    fn bad_definitions_are_named() {
        let e = hash_of("p/msg/T", "Missing m\n", &[]).expect_err("missing");
        assert_eq!(e.detail, "referenced type p/msg/Missing has no definition");
        let e = parse_msg("p/msg/T", "int32[x] a\n").expect_err("bad size");
        assert!(e.detail.contains("array size 'x'"), "{e}");
        assert!(parse_msg("p/msg/T", "int32\n").is_err());
        assert!(parse_msg("p/msg/T", "a/b/c/d x\n").is_err());
    }
}
