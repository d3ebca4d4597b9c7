//! The README stays true: its parameter table lists exactly `Config::default().flatten()`
//! (names and defaults, which tests/params_file.rs ties to the shipped params file), and its
//! topic table exactly the node's topics (`ros::topics::topics`, with use_sim_time on so /clock
//! is included), names, types and directions.

use filament_qc::core::config::Config;
use filament_qc::ros::topics::{topics, Direction};

fn doc() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).expect("README.md")
}

/// Rows of the markdown table that follows the line `heading`, as trimmed cells.
fn table(text: &str, heading: &str) -> Vec<Vec<String>> {
    let mut lines = text.lines().skip_while(|l| l.trim() != heading).skip(1);
    let mut rows = Vec::new();
    let mut started = false;
    for l in lines.by_ref() {
        let l = l.trim();
        if !l.starts_with('|') {
            if started {
                break;
            }
            continue;
        }
        started = true;
        let cells: Vec<String> = l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect();
        if cells.iter().all(|c| c.chars().all(|ch| ch == '-' || ch == ':')) {
            continue;
        }
        rows.push(cells);
    }
    rows.into_iter().skip(1).collect()
}

fn code(cell: &str) -> String {
    cell.trim().trim_matches('`').to_string()
}

/// Block-style YAML sequences as the table writes them: `[a, b]`.
fn flow(v: &str) -> String {
    if !v.starts_with("- ") {
        return v.to_string();
    }
    let items: Vec<&str> = v.lines().map(|l| l.trim().trim_start_matches("- ")).collect();
    format!("[{}]", items.join(", "))
}

#[test]
fn params_table_matches_config_defaults() {
    let rows = table(&doc(), "## Parameters");
    let got: Vec<(String, String)> = rows.iter().map(|r| (code(&r[0]), code(&r[1]))).collect();
    let want: Vec<(String, String)> = Config::default().flatten().into_iter().map(|(n, v)| (n, flow(&v))).collect();
    let expected_rows: Vec<String> = want.iter().map(|(n, v)| format!("| `{n}` | `{v}` | |")).collect();
    assert_eq!(got, want, "README parameter table drifted; expected rows:\n{}", expected_rows.join("\n"));
}

#[test]
fn topic_table_matches_the_node() {
    let rows = table(&doc(), "## Topics");
    let got: Vec<(String, String, String)> =
        rows.iter().map(|r| (code(&r[0]), code(&r[1]), r[2].to_lowercase())).collect();
    let config = Config { use_sim_time: true, ..Config::default() };
    let want: Vec<(String, String, String)> = topics(&config)
        .into_iter()
        .map(|t| {
            let dir = match t.direction {
                Direction::Subscribe => "subscribed",
                Direction::Publish => "published",
            };
            (t.name, t.msg_type.to_string(), dir.to_string())
        })
        .collect();
    let expected: Vec<String> = topics(&config)
        .iter()
        .zip(&want)
        .map(|(t, w)| format!("| `{}` | `{}` | {} | {} | |", w.0, w.1, w.2, t.qos.describe()))
        .collect();
    assert_eq!(got, want, "README topic table drifted; expected rows:\n{}", expected.join("\n"));
}
