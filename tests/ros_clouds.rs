//! Malformed PointCloud2 on the wire, seen where an operator sees it: the recording of
//! tests/malformed_clouds.rs (every malformed case of issue #12, each followed by the good demo
//! scan; the cases and their texts are `common::clouds`'s) published by the independent Cyclone
//! DDS peer (tests/python/ros_peer.py, `--may-fail`) to the live node, in a private
//! loopback-only network namespace. The replay of the same recording is the reference:
//! - each scan the replay fails is an ERROR on the node's `/diagnostics` with the replay's
//!   reason (which is the case's expected text), logged once, and on `/rosout` once;
//! - every scan the replay processes (the good ones, the big-endian copy, the one with NaN, Inf
//!   and (0, 0, 0) points) is published as the replay's, so each bad scan leaves the next one
//!   alone; the dropped points are counted on `/diagnostics` and logged once, as the replay logs
//!   them.

mod common;
mod ros_common;

use common::clouds::{cases, demo_scan, dropped, recording, root};
use ros_common::*;
use serde_json::Value;

/// The messages of `doc`'s /rosout equal to `text`.
fn rosout_count(doc: &Value, text: &str) -> usize {
    doc["rosout"].as_array().expect("rosout").iter().filter(|l| l["msg"] == text).count()
}

/// The node's own log lines (not ros2-client's echo of /rosout) containing `text`.
fn logged(node_log: &str, text: &str) -> usize {
    node_log.lines().filter(|l| l.contains("ros::logger:") && l.contains(text)).count()
}

#[test]
fn malformed_clouds_on_the_wire_are_explained_as_the_replay_explains_them() {
    const NAME: &str = "malformed_clouds_on_the_wire_are_explained_as_the_replay_explains_them";
    if !enter_netns(NAME) {
        return;
    }
    let good = demo_scan();
    let cases = cases(&good);
    let bad: Vec<_> = cases.iter().map(|c| c.1.clone()).collect();
    let tmp = tempfile::tempdir().expect("tempdir");
    let rec = tmp.path().join("malformed.mcap");
    std::fs::write(&rec, recording(&good, &bad)).expect("write");
    let design = root().join("recordings/demo_design.stl");
    let (expected, replay_failed) = expected_messages_and_failures(&rec, &design, tmp.path(), &shipped_config());
    // Bad case k is the recording's scan 2k, a second apart from the demo scan's stamp.
    let stamp = |k: usize| good.header.stamp.to_ns() + 2 * k as i64 * 1_000_000_000;
    let want: Vec<(i64, String)> =
        cases.iter().enumerate().filter_map(|(k, c)| c.2.clone().map(|text| (stamp(k), text))).collect();
    assert_eq!(replay_failed, want, "the replay's reasons are the cases' texts");

    let options = RunOptions { peer_flags: &["--may-fail", "--rosout"], ..Default::default() };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    let failed: Vec<(i64, u64, String)> = run.doc["failed"]
        .as_array()
        .expect("failed")
        .iter()
        .map(|f| {
            let stamp = f["stamp"][0].as_i64().unwrap_or(0) * 1_000_000_000 + f["stamp"][1].as_i64().unwrap_or(0);
            (stamp, f["level"].as_u64().unwrap_or(9), f["message"].as_str().unwrap_or("").to_string())
        })
        .collect();
    let want_status: Vec<(i64, u64, String)> =
        want.iter().map(|(s, text)| (*s, 2, format!("scan not processed: {text}"))).collect();
    assert_eq!(failed, want_status, "the node's ERROR statuses");
    for (s, text) in &want {
        let line = format!("scan {s} not processed: {text}");
        assert_eq!(logged(&run.node_log, &line), 1, "{line:?} not logged once:\n{}", run.node_log);
        assert_eq!(rosout_count(&run.doc, &line), 1, "{line:?} not on /rosout once");
    }
    compare_scans(&run.doc, &expected);

    // The scan with NaN, Inf and (0, 0, 0) points: processed, what was dropped counted.
    let k = cases.iter().position(|c| c.0 == "NaN, Inf and (0, 0, 0) points").expect("case");
    let (non_finite, no_return) = dropped(&cases[k].1);
    let scan = run.doc["scans"]
        .as_array()
        .expect("scans")
        .iter()
        .find(|s| s["stamp"][0].as_i64() == Some(stamp(k).div_euclid(1_000_000_000)))
        .expect("the scan with dropped points was processed");
    let values = &scan["diagnostics"]["status"][0]["values"];
    let value = |key: &str| values.as_array().and_then(|v| v.iter().find(|kv| kv["key"] == key)).map(|kv| &kv["value"]);
    let counted = (value("points_non_finite"), value("points_no_return"));
    assert_eq!(counted, (Some(&non_finite.to_string().into()), Some(&no_return.to_string().into())), "{values}");
    let kept = good.width as usize - non_finite - no_return;
    let line = format!(
        "scan {}: dropped {non_finite} non-finite and {no_return} (0, 0, 0) no-return point(s), kept {kept}",
        stamp(k)
    );
    assert_eq!(logged(&run.node_log, &line), 1, "{line:?} not logged once:\n{}", run.node_log);
    assert_eq!(rosout_count(&run.doc, &line), 1, "{line:?} not on /rosout once");
    println!("PEER OK");
}
