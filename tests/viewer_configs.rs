//! The shipped viewer configurations (launch-config/filament_qc.rviz, a RViz 2 display config,
//! and launch-config/filament_qc.foxglove.json, a Foxglove layout) stay true to the node: every
//! topic they show is one the node has, RViz subscribes with a QoS that matches the node's
//! writer, the fixed frame is the design frame, the colour channel is a field of
//! `~/face_points`, plotted message fields exist in the .msg files, and the layout uses every
//! panel it configures.

use filament_qc::core::config::Config;
use filament_qc::core::geometry::Face;
use filament_qc::core::pipeline::FacePoints;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::outputs;
use filament_qc::msgs::std_msgs::Header;
use filament_qc::ros::qos_match::{incompatible, EndpointQos};
use filament_qc::ros::topics::{topics, Direction, TopicSpec};
use serde_json::Value;
use std::collections::BTreeSet;

fn read(rel: &str) -> String {
    std::fs::read_to_string(format!("{}/{rel}", env!("CARGO_MANIFEST_DIR"))).expect(rel)
}

/// The node's topics under the default node name and namespace.
fn node_topics() -> Vec<(String, TopicSpec)> {
    let config = Config { use_sim_time: true, ..Config::default() };
    topics(&config).into_iter().map(|t| (t.name.replace('~', "/filament_qc"), t)).collect()
}

fn topic(name: &str) -> TopicSpec {
    node_topics().into_iter().find(|(n, _)| n == name).map(|(_, t)| t).unwrap_or_else(|| {
        panic!("{name} is not a topic of the node: {:?}", node_topics().iter().map(|t| &t.0).collect::<Vec<_>>())
    })
}

/// Field names of `~/face_points`, from the node's own builder.
fn face_point_fields() -> Vec<String> {
    let face = Face::planar([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], 1.0, 1.0);
    let points = FacePoints { u: vec![0.1], v: vec![0.1], d: vec![0.001], edge: Vec::new() };
    let cloud = outputs::face_cloud(&points, &face, &[], &Header::new(Time { sec: 0, nanosec: 0 }, "wall"));
    cloud.fields.iter().map(|f| f.name.clone()).collect()
}

fn rviz_displays(doc: &serde_norway::Value) -> Vec<serde_norway::Value> {
    doc["Visualization Manager"]["Displays"].as_sequence().expect("Visualization Manager: Displays").clone()
}

#[test]
fn rviz_config_shows_the_node_topics_with_matching_qos() {
    let doc: serde_norway::Value = serde_norway::from_str(&read("launch-config/filament_qc.rviz")).expect("rviz YAML");
    let fixed = doc["Visualization Manager"]["Global Options"]["Fixed Frame"].as_str();
    assert_eq!(fixed, Some(Config::default().frames.design.as_str()), "the fixed frame must be the design frame");
    let mut shown = BTreeSet::new();
    for d in rviz_displays(&doc) {
        let Some(name) = d["Topic"]["Value"].as_str() else { continue };
        let spec = topic(name);
        let reader = EndpointQos {
            reliable: d["Topic"]["Reliability Policy"].as_str() == Some("Reliable"),
            transient_local: d["Topic"]["Durability Policy"].as_str() == Some("Transient Local"),
        };
        if spec.direction == Direction::Publish {
            let writer = EndpointQos::from(spec.qos);
            assert_eq!(incompatible(writer, reader), None, "RViz would never receive {name}: {reader:?} vs {writer:?}");
            // A latched output should be read latched, so RViz shows the last result at once.
            assert_eq!(reader.transient_local, writer.transient_local, "{name}: durability differs from the node's");
        }
        shown.insert(name.to_string());
    }
    for want in ["/filament_qc/markers", "/filament_qc/face_points", "/filament_qc/deviation_map"] {
        assert!(shown.contains(want), "the RViz config does not show {want}");
    }
    let face = rviz_displays(&doc)
        .into_iter()
        .find(|d| d["Topic"]["Value"].as_str() == Some("/filament_qc/face_points"))
        .expect("face points display");
    assert_eq!(face["Class"].as_str(), Some("rviz_default_plugins/PointCloud2"));
    let channel = face["Channel Name"].as_str().expect("Channel Name");
    assert!(face_point_fields().iter().any(|f| f == channel), "{channel} is not a field of ~/face_points");
}

fn json_strings<'a>(v: &'a Value, key: &str, out: &mut Vec<&'a str>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if k == key {
                    if let Some(s) = x.as_str() {
                        out.push(s);
                    }
                }
                json_strings(x, key, out);
            }
        }
        Value::Array(a) => a.iter().for_each(|x| json_strings(x, key, out)),
        _ => {}
    }
}

fn layout_panels<'a>(v: &'a Value, out: &mut Vec<&'a str>) {
    match v {
        Value::String(s) => out.push(s),
        Value::Object(m) => ["first", "second"].iter().filter_map(|k| m.get(*k)).for_each(|x| layout_panels(x, out)),
        _ => {}
    }
}

#[test]
fn foxglove_layout_shows_the_node_topics() {
    let doc: Value = serde_json::from_str(&read("launch-config/filament_qc.foxglove.json")).expect("layout JSON");
    let panels = doc["configById"].as_object().expect("configById");
    let mut used = Vec::new();
    layout_panels(&doc["layout"], &mut used);
    let configured: BTreeSet<&str> = panels.keys().map(String::as_str).collect();
    assert_eq!(used.iter().copied().collect::<BTreeSet<_>>(), configured, "layout and configById differ");

    let three_d = &panels["3D!filament_qc"];
    assert_eq!(three_d["followTf"].as_str(), Some(Config::default().frames.design.as_str()));
    let scene_topics = three_d["topics"].as_object().expect("3D topics");
    for name in scene_topics.keys() {
        topic(name);
    }
    let field = three_d["topics"]["/filament_qc/face_points"]["colorField"].as_str().expect("colorField");
    assert!(face_point_fields().iter().any(|f| f == field), "{field} is not a field of ~/face_points");

    let mut names = Vec::new();
    json_strings(&doc, "imageTopic", &mut names);
    json_strings(&doc, "topicPath", &mut names);
    json_strings(&doc, "topicToRender", &mut names);
    assert!(names.len() >= 3, "{names:?}");
    for name in names {
        topic(name);
    }

    // Plotted paths: /topic.layers[:].field, the field declared in LayerQuality.msg.
    let layer_msg = read("msg/msg/LayerQuality.msg");
    let mut paths = Vec::new();
    json_strings(&doc, "value", &mut paths);
    assert!(!paths.is_empty());
    for p in paths {
        let (name, rest) = p.split_once('.').expect("topic.path");
        topic(name);
        let field = rest.rsplit('.').next().expect("field");
        assert!(
            layer_msg.lines().any(|l| l.split_whitespace().nth(1) == Some(field)),
            "{field} is not a field of LayerQuality.msg"
        );
    }
}
