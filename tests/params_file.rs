//! The shipped params file is the one source of truth beside the struct defaults: they must agree.

use filament_qc::core::config::Config;

#[test]
fn shipped_params_file_equals_defaults() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/launch-config/filament_qc.yaml");
    let text = std::fs::read_to_string(path).expect("params file");
    let config = Config::from_ros_params_yaml(&text, path, "filament_qc").expect("valid params");
    assert_eq!(config, Config::default(), "launch-config/filament_qc.yaml and Config::default() drifted apart");
}

#[test]
fn shipped_params_file_names_every_parameter() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/launch-config/filament_qc.yaml");
    let text = std::fs::read_to_string(path).expect("params file");
    for (name, _) in Config::default().flatten() {
        let leaf = name.rsplit('.').next().unwrap_or(&name);
        assert!(text.contains(&format!("{leaf}:")), "parameter {name} missing from the params file");
    }
}
