//! Checks that every serde mirror has the fields of its `.msg` definition, in the same order.

use super::schemas::{field_names, known_types};
use super::*;
use serde::de::{Deserializer, IgnoredAny, MapAccess, Visitor};
use serde::Serialize;
use std::fmt;

/// Top-level key order of a JSON object, as written (serde_json writes struct fields in
/// declaration order, and CDR order is declaration order too).
fn key_order<T: Serialize>(value: &T) -> Vec<String> {
    struct Keys;
    impl<'de> Visitor<'de> for Keys {
        type Value = Vec<String>;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("an object")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Vec<String>, A::Error> {
            let mut keys = Vec::new();
            while let Some(key) = map.next_key::<String>()? {
                map.next_value::<IgnoredAny>()?;
                keys.push(key);
            }
            Ok(keys)
        }
    }
    let json = serde_json::to_string(value).expect("serialize");
    let mut de = serde_json::Deserializer::from_str(&json);
    de.deserialize_map(Keys).expect("keys")
}

#[test]
fn serde_mirrors_match_msg_definitions() {
    let mirrors: Vec<(&str, Vec<String>)> = vec![
        ("builtin_interfaces/Time", key_order(&builtin_interfaces::Time::default())),
        ("std_msgs/Header", key_order(&std_msgs::Header::default())),
        ("sensor_msgs/PointField", key_order(&sensor_msgs::PointField::default())),
        ("sensor_msgs/PointCloud2", key_order(&sensor_msgs::PointCloud2::default())),
        ("sensor_msgs/Image", key_order(&sensor_msgs::Image::default())),
        ("geometry_msgs/Point", key_order(&geometry_msgs::Point::default())),
        ("geometry_msgs/Quaternion", key_order(&geometry_msgs::Quaternion::default())),
        ("geometry_msgs/Pose", key_order(&geometry_msgs::Pose::default())),
        ("geometry_msgs/PoseStamped", key_order(&geometry_msgs::PoseStamped::default())),
        ("geometry_msgs/Vector3", key_order(&geometry_msgs::Vector3::default())),
        ("geometry_msgs/Transform", key_order(&geometry_msgs::Transform::default())),
        ("geometry_msgs/TransformStamped", key_order(&geometry_msgs::TransformStamped::default())),
        ("nav_msgs/Path", key_order(&nav_msgs::Path::default())),
        ("tf2_msgs/TFMessage", key_order(&tf2_msgs::TFMessage::default())),
        ("builtin_interfaces/Duration", key_order(&visualization_msgs::Duration::default())),
        ("std_msgs/ColorRGBA", key_order(&visualization_msgs::ColorRGBA::default())),
        ("sensor_msgs/CompressedImage", key_order(&visualization_msgs::CompressedImage::default())),
        ("visualization_msgs/UVCoordinate", key_order(&visualization_msgs::UVCoordinate::default())),
        ("visualization_msgs/MeshFile", key_order(&visualization_msgs::MeshFile::default())),
        ("visualization_msgs/Marker", key_order(&visualization_msgs::Marker::default())),
        ("visualization_msgs/MarkerArray", key_order(&visualization_msgs::MarkerArray::default())),
        ("diagnostic_msgs/KeyValue", key_order(&diagnostic_msgs::KeyValue::default())),
        ("diagnostic_msgs/DiagnosticStatus", key_order(&diagnostic_msgs::DiagnosticStatus::default())),
        ("diagnostic_msgs/DiagnosticArray", key_order(&diagnostic_msgs::DiagnosticArray::default())),
        ("filament_qc_msgs/Filament", key_order(&filament_qc::Filament::default())),
        ("filament_qc_msgs/FilamentArray", key_order(&filament_qc::FilamentArray::default())),
        ("filament_qc_msgs/LayerQuality", key_order(&filament_qc::LayerQuality::default())),
        ("filament_qc_msgs/QualityReport", key_order(&filament_qc::QualityReport::default())),
    ];
    for (name, keys) in &mirrors {
        let expected = field_names(name).expect("defined");
        assert_eq!(keys, &expected, "{name}");
    }
    let mut covered: Vec<&str> = mirrors.iter().map(|(n, _)| *n).collect();
    let mut defined: Vec<&str> = known_types().collect();
    covered.sort_unstable();
    defined.sort_unstable();
    assert_eq!(covered, defined, "every schema type has a mirror checked here");
}
