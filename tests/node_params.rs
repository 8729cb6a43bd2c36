//! `rioc node` arguments: ROS parameter files, -p overrides, remapping, domain.

use rioc::ros::params::{parse_ros_args, LogLevel, NodeParams};
use std::path::{Path, PathBuf};

fn args(s: &str) -> Vec<String> {
    s.split_whitespace().map(String::from).collect()
}

fn repo_file(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn temp_yaml(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rioc_node_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn config_node_yaml_holds_exactly_the_defaults() {
    let a = parse_ros_args(&[], None, Some(&repo_file("config/node.yaml"))).expect("parses");
    // The file's `arm_config: arm.yaml` is relative to the file itself.
    assert_eq!(a.params.arm_config, repo_file("config/arm.yaml"));
    let defaults = NodeParams {
        arm_config: a.params.arm_config.clone(),
        ..NodeParams::default()
    };
    assert_eq!(a.params, defaults);
    let b = parse_ros_args(&[], None, None).expect("no file");
    assert_eq!(b.params, NodeParams::default());
    assert_eq!(a.node_name, "rioc");
    assert_eq!(a.namespace, "/");
    assert_eq!(a.domain_id, 0);
    assert_eq!(a.log_level, LogLevel::Info);
    assert_eq!(a.topic("~/cost_weights").unwrap(), "/rioc/cost_weights");
    assert_eq!(a.topic("/joint_states").unwrap(), "/joint_states");
    assert_eq!(a.topic("diagnostics").unwrap(), "/diagnostics");
}

#[test]
fn overrides_apply_after_files_in_order() {
    let f1 = temp_yaml(
        "a.yaml",
        "/**:\n  ros__parameters:\n    bar_x: 0.5\n    queue_capacity: 3\nother_node:\n  ros__parameters:\n    bar_x: 9.0\n",
    );
    let f2 = temp_yaml(
        "b.yaml",
        "rioc:\n  ros__parameters:\n    bar_x: 0.6\n    segmenter:\n      onset_speed: 0.5\n",
    );
    let line = format!(
        "--ros-args -p segmenter.joint_names:=[j1,j2] --params-file {} --params-file {} -p bar_x:=0.65 -p method:=bilevel -p segmenter.boundary_shape:=doc",
        f1.display(),
        f2.display()
    );
    let a = parse_ros_args(&args(&line), Some("42"), None).expect("parses");
    assert_eq!(a.params.bar_x, 0.65);
    assert_eq!(a.params.queue_capacity, 3);
    assert_eq!(a.params.segmenter.onset_speed, 0.5);
    assert_eq!(
        a.params.segmenter.joint_names,
        ["j1".to_string(), "j2".to_string()]
    );
    assert_eq!(a.params.method, rioc::report::Method::Bilevel);
    assert_eq!(
        a.params.segmenter.boundary_shape,
        rioc::segment::BoundaryShape::Doc
    );
    assert_eq!(
        a.params.segmenter.offset_speed,
        NodeParams::default().segmenter.offset_speed
    );
    assert_eq!(a.domain_id, 42);
}

#[test]
fn remapping_node_name_and_namespace() {
    let a = parse_ros_args(
        &args("--ros-args -r __node:=ident -r __ns:=/lab -r /joint_states:=/arm/joint_states -r ~/cost_weights:=weights -r other:/diagnostics:=/x --log-level warn"),
        None,
        None,
    )
    .expect("parses");
    assert_eq!(a.fully_qualified_name(), "/lab/ident");
    assert_eq!(a.topic("/joint_states").unwrap(), "/arm/joint_states");
    assert_eq!(a.topic("~/cost_weights").unwrap(), "/lab/weights");
    assert_eq!(
        a.topic("~/reconstruction").unwrap(),
        "/lab/ident/reconstruction"
    );
    // A rule for another node does not apply.
    assert_eq!(a.topic("/diagnostics").unwrap(), "/diagnostics");
    assert_eq!(a.log_level, LogLevel::Warn);
    // Node-name-specific parameter file entries follow the new name.
    let f = temp_yaml(
        "c.yaml",
        "/lab/ident:\n  ros__parameters:\n    bar_x: 0.4\nrioc:\n  ros__parameters:\n    bar_x: 0.3\n",
    );
    let line = format!(
        "--ros-args -r __node:=ident -r __ns:=lab --params-file {}",
        f.display()
    );
    assert_eq!(
        parse_ros_args(&args(&line), None, None)
            .unwrap()
            .params
            .bar_x,
        0.4
    );
}

fn err(line: &str, domain: Option<&str>) -> String {
    parse_ros_args(&args(line), domain, None)
        .expect_err(line)
        .to_string()
}

#[test]
fn bad_arguments_say_what_is_wrong() {
    let e = err("--ros-args -p bar_y:=1", None);
    assert!(e.contains("bar_y"), "{e}");
    let e = err("--ros-args -p bar_x:=far", None);
    assert!(e.contains("bar_x") && e.contains("invalid type"), "{e}");
    let e = err("--ros-args -p segmenter.onset_speed:=0.01", None);
    assert!(e.contains("offset_speed"), "{e}");
    let e = err("--ros-args -p segmenter.boundary_shape:=cubic", None);
    assert!(
        e.contains("boundary_shape") && e.contains("minimum_jerk") && e.contains("doc"),
        "{e}"
    );
    let e = err("--ros-args -p bar_x", None);
    assert!(e.contains("NAME:=VALUE"), "{e}");
    let e = err("--ros-args -p", None);
    assert!(e.contains("needs a value"), "{e}");
    let e = err("--ros-args --enclave /x", None);
    assert!(e.contains("unknown ROS argument '--enclave'"), "{e}");
    let e = err("-p bar_x:=1", None);
    assert!(e.contains("unexpected argument '-p'"), "{e}");
    let e = err("--ros-args -r /a:=/b//c", None);
    assert!(e.contains("/b//c"), "{e}");
    let e = err("", Some("300"));
    assert!(e.contains("ROS_DOMAIN_ID '300'"), "{e}");
    let e = err("", Some("x"));
    assert!(e.contains("ROS_DOMAIN_ID 'x'"), "{e}");
    let e = err("--ros-args --params-file /nonexistent/p.yaml", None);
    assert!(e.contains("/nonexistent/p.yaml"), "{e}");
    let f = temp_yaml("d.yaml", "rioc:\n  parameters:\n    bar_x: 1\n");
    let e = err(&format!("--ros-args --params-file {}", f.display()), None);
    assert!(e.contains("ros__parameters"), "{e}");
    let e = err("--ros-args -p queue_capacity:=0", None);
    assert!(e.contains("queue_capacity"), "{e}");
    let e = err("--ros-args --log-level loud", None);
    assert!(e.contains("loud"), "{e}");
}
