//! report.html in a real headless browser (Debian's `chromium`, which tests/run_all.sh installs):
//! the page loads with no network at all (a private network namespace when we are root, and
//! chromium's own network features off), every embedded image decodes (a copy of the page with
//! a small script marks each `<img>` whose naturalWidth > 0, read back with --dump-dom), and a
//! screenshot is written and is a picture, not a blank page.
//!
//! The browser comes from `FQC_CHROMIUM` or `chromium` on PATH. Without it the test fails when
//! we are root or `FQC_REQUIRE_INTEROP=1` (CI installs it), and otherwise skips with a note.

use filament_qc::core::config::Config;
use filament_qc::document::FilamentsDocument;
use filament_qc::replay::{self, Extras, ReplayOptions};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

fn chromium() -> Option<PathBuf> {
    let candidate = std::env::var_os("FQC_CHROMIUM").map(PathBuf::from).unwrap_or_else(|| "chromium".into());
    let ok = Command::new(&candidate)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(candidate);
    }
    let required = std::env::var("FQC_REQUIRE_INTEROP").as_deref() == Ok("1") || is_root();
    let note = format!(
        "{} not found (install Debian's `chromium`, as tests/run_all.sh does, or set FQC_CHROMIUM)",
        candidate.display()
    );
    assert!(!required, "the report browser test must run here (root or FQC_REQUIRE_INTEROP=1) but {note}");
    eprintln!("\n\n***** NOTE: SKIPPING the headless-browser test of report.html: {note} *****\n\n");
    None
}

/// Runs chromium headless on `page` with `args`, without network, within a time limit; stdout.
fn run_chromium(browser: &Path, page: &Path, args: &[String]) -> String {
    let profile = tempfile::tempdir().expect("profile dir");
    let mut flags: Vec<String> = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-extensions",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    flags.push(format!("--user-data-dir={}", profile.path().display()));
    flags.extend(args.iter().cloned());
    flags.push(format!("file://{}", page.display()));
    // As root: a network namespace of our own with nothing in it, so no request can leave.
    let mut cmd = if is_root() && Command::new("unshare").args(["-n", "true"]).status().is_ok_and(|s| s.success()) {
        let mut c = Command::new("unshare");
        c.arg("-n").arg(browser);
        c
    } else {
        Command::new(browser)
    };
    let out_dir = tempfile::tempdir().expect("out dir");
    let (out_path, err_path) = (out_dir.path().join("stdout"), out_dir.path().join("stderr"));
    let mut child = cmd
        .args(&flags)
        .stdout(std::fs::File::create(&out_path).expect("stdout"))
        .stderr(std::fs::File::create(&err_path).expect("stderr"))
        .spawn()
        .expect("start chromium");
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("chromium did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
    assert!(status.success(), "chromium failed ({status}):\n{stderr}");
    std::fs::read_to_string(&out_path).expect("stdout")
}

/// The demo replayed with its labels: a report with a figure, the height plot and Figure 6.
fn demo_report(dir: &Path) -> PathBuf {
    let options = ReplayOptions {
        recording: root().join("recordings/demo.mcap"),
        design: Some(root().join("recordings/demo_design.stl")),
        out: dir.to_path_buf(),
        config: Config::default(),
    };
    let text = std::fs::read_to_string(root().join("recordings/demo_labels.json")).expect("labels");
    let labels: FilamentsDocument = serde_json::from_str(&text).expect("labels parse");
    let extras = Extras { labels: Some(labels), on_progress: None };
    replay::run_full(&options, extras, &mut |_, _| {}).expect("replay");
    dir.join("report.html")
}

#[test]
fn report_is_self_contained_and_renders_in_a_headless_browser() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = demo_report(dir.path());
    let html = std::fs::read_to_string(&report).expect("report");
    // Nothing to fetch: every picture is a data URI, no script, stylesheet or font from elsewhere.
    for needle in ["http://", "https://", "<script", "<link", "@import", "url("] {
        assert!(!html.contains(needle), "report.html contains {needle:?}");
    }
    let images = html.matches("<img ").count();
    assert_eq!(images, html.matches("src=\"data:image/png;base64,").count());
    assert_eq!(images, 3, "figure, height plot and Figure 6 chart");
    for section in ["Table 1", "One-to-one matching", "Figure 6", "planned thickness", "confidence", "DISCONTINUOUS"] {
        assert!(html.contains(section), "no {section:?} in the report");
    }

    let Some(browser) = chromium() else { return };
    // Every image decodes: a copy with a script that marks them once the page has loaded.
    let marker = "<script>window.addEventListener('load',function(){var m=document.images,ok=0;\
                  for(var i=0;i<m.length;i++){if(m[i].complete&&m[i].naturalWidth>0){ok++;}}\
                  document.body.setAttribute('data-decoded',ok+' of '+m.length);});</script>";
    let probe = dir.path().join("probe.html");
    std::fs::write(&probe, html.replace("</body>", &format!("{marker}</body>"))).expect("probe");
    let dom = run_chromium(&browser, &probe, &["--dump-dom".into(), "--virtual-time-budget=5000".into()]);
    let expected = format!("data-decoded=\"{images} of {images}\"");
    assert!(
        dom.contains(&expected),
        "not every image decoded; body says {:?}",
        dom.split("data-decoded").nth(1).map(|s| &s[..s.len().min(20)])
    );

    // A screenshot of the report itself, checked to be a picture.
    let shot = dir.path().join("report.png");
    run_chromium(
        &browser,
        &report,
        &[format!("--screenshot={}", shot.display()), "--window-size=1300,1800".into(), "--hide-scrollbars".into()],
    );
    let img = image::open(&shot).expect("screenshot decodes").to_rgb8();
    assert_eq!(img.dimensions(), (1300, 1800));
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    let non_white = colours.iter().filter(|c| c.iter().any(|&v| v < 235)).count();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 200, "screenshot has only {} colours: blank?", colours.len());
    assert!(non_white > img.pixels().len() / 10, "screenshot is mostly white ({non_white} dark pixels)");
    // The deviation map is on screen: many reddish pixels of the colour map.
    let reddish = img.pixels().filter(|p| p.0[0] > 200 && p.0[1] < 200 && p.0[2] < 200).count();
    assert!(reddish > 20_000, "no deviation map on the screenshot ({reddish} red pixels)");
}
