//! The ROS package `filament_qc` (package.xml at the root, built by colcon with
//! cargo-ament-build) stays consistent with Cargo.toml and with its launch file. These checks
//! need no ROS or colcon; tests/colcon_build.sh builds the package and checks the install layout.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn child_text<'a>(node: roxmltree::Node<'a, 'a>, tag: &str) -> Option<&'a str> {
    node.children().find(|n| n.has_tag_name(tag)).and_then(|n| n.text()).map(str::trim)
}

/// The `[package.metadata.ros] install_to_share` entries of Cargo.toml (one array on one line).
fn install_to_share() -> Vec<String> {
    let cargo = read("Cargo.toml");
    let line = cargo
        .lines()
        .find(|l| l.trim_start().starts_with("install_to_share"))
        .expect("Cargo.toml has [package.metadata.ros] install_to_share");
    line.split('"').skip(1).step_by(2).map(String::from).collect()
}

#[test]
fn package_xml_names_the_cargo_package() {
    // cargo-ament-build installs into lib/<Cargo package name>/ and share/<Cargo package name>/,
    // while `ros2 run` and `ros2 launch` look under package.xml's name: the two must be equal.
    let text = read("package.xml");
    let doc = roxmltree::Document::parse(&text).expect("package.xml is well-formed XML");
    let package = doc.root_element();
    assert_eq!(package.tag_name().name(), "package");
    assert_eq!(package.attribute("format"), Some("3"));
    assert_eq!(child_text(package, "name"), Some(env!("CARGO_PKG_NAME")));
    assert_eq!(child_text(package, "version"), Some(env!("CARGO_PKG_VERSION")));
    assert_eq!(child_text(package, "license"), Some(env!("CARGO_PKG_LICENSE")));
    let export = package.children().find(|n| n.has_tag_name("export")).expect("<export>");
    assert_eq!(child_text(export, "build_type"), Some("ament_cargo"));
    let maintainer = package.children().find(|n| n.has_tag_name("maintainer")).expect("<maintainer>");
    assert!(maintainer.attribute("email").is_some_and(|e| e.contains('@')), "maintainer needs an e-mail");
    // The interface package is a separate colcon package (msg/), not part of this one.
    let msg_text = read("msg/package.xml");
    let msg = roxmltree::Document::parse(&msg_text).expect("msg/package.xml is well-formed XML");
    assert_eq!(child_text(msg.root_element(), "name"), Some("filament_qc_msgs"));
}

#[test]
fn launch_file_starts_the_package_node() {
    let text = read("launch-config/filament_qc.launch.xml");
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let node = doc.descendants().find(|n| n.has_tag_name("node")).expect("<node>");
    assert_eq!(node.attribute("pkg"), Some(env!("CARGO_PKG_NAME")));
    let exe = Path::new(env!("CARGO_BIN_EXE_filament-qc")).file_name().and_then(|n| n.to_str());
    assert_eq!(node.attribute("exec"), exe, "exec must be the binary's file name");
    assert_eq!(node.attribute("name"), Some("filament_qc"));
    let args = node.attribute("args").expect("args");
    assert!(args.starts_with("node ") && args.contains("--design $(var design)"), "{args}");
    assert!(!args.contains("--ros-args"), "ROS arguments belong in <param>/<remap>, so launch_ros scoping applies");
    let params: Vec<_> = node.children().filter(|n| n.has_tag_name("param")).collect();
    assert!(params.iter().any(|p| p.attribute("from") == Some("$(var params)")), "params file as <param from>");
    assert!(params.iter().any(|p| p.attribute("name") == Some("use_sim_time")));
    assert!(node.children().any(|n| n.has_tag_name("remap") && n.attribute("to") == Some("$(var scan)")));

    let arg = |name: &str| {
        doc.descendants()
            .find(|n| n.has_tag_name("arg") && n.attribute("name") == Some(name))
            .map(|n| n.attribute("default"))
    };
    // An absolute namespace on <node> would override the namespace pushed by an including file.
    let ns = arg("namespace").expect("namespace arg").expect("namespace default");
    assert!(!ns.starts_with('/'), "namespace default {ns:?} is absolute");
    assert_eq!(node.attribute("namespace"), Some("$(var namespace)"));
    for used in ["design", "params", "scan", "use_sim_time"] {
        assert!(arg(used).is_some() && text.contains(&format!("$(var {used})")), "{used}");
    }

    // The default params file sits beside the launch file both in launch-config/ and, once
    // installed, in share/filament_qc/.
    let default = arg("params").expect("params arg").expect("params default");
    let file = default.strip_prefix("$(dirname)/").expect("params default is $(dirname)/FILE");
    assert!(root().join("launch-config").join(file).is_file(), "launch-config/{file}");
    let installed: Vec<String> = install_to_share();
    let names: Vec<&str> = installed.iter().filter_map(|p| Path::new(p).file_name()?.to_str()).collect();
    assert!(names.contains(&file) && names.contains(&"filament_qc.launch.xml"), "install_to_share = {installed:?}");
}

#[test]
fn installed_share_files_exist() {
    let entries = install_to_share();
    assert!(!entries.is_empty());
    for entry in entries {
        assert!(root().join(&entry).is_file(), "install_to_share entry {entry} is not a file");
    }
}
