//! Progress of a long replay on stderr: an indicatif bar (scans done of total, points per
//! second, time left) on a terminal; one plain line per scan when stderr is a file or a pipe
//! (CI logs), so nothing is lost to carriage returns.

use filament_qc::replay::Progress;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

pub struct ScanProgress {
    bar: Option<ProgressBar>,
    started: Instant,
    points: u64,
}

impl ScanProgress {
    pub fn new() -> Self {
        Self { bar: None, started: Instant::now(), points: 0 }
    }

    fn bar(&mut self, total: usize) -> &ProgressBar {
        self.bar.get_or_insert_with(|| {
            let bar = ProgressBar::new(total as u64);
            let style = ProgressStyle::with_template("{bar:30} scan {pos}/{len} {msg}, {eta} left")
                .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        })
    }

    pub fn update(&mut self, p: Progress) {
        self.points += p.points as u64;
        let elapsed = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = self.points as f64 / elapsed;
        if std::io::stderr().is_terminal() {
            let bar = self.bar(p.total);
            bar.set_position(p.done as u64);
            bar.set_message(format!("{:.2} M points/s", rate / 1e6));
        } else {
            let left = if p.done > 0 { elapsed / p.done as f64 * p.total.saturating_sub(p.done) as f64 } else { 0.0 };
            eprintln!("progress: scan {}/{}, {:.2} M points/s, {left:.0} s left", p.done, p.total, rate / 1e6);
        }
    }

    /// Prints `text` to stdout without tearing the bar (hidden while it is printed).
    pub fn print(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| print!("{text}")),
            None => print!("{text}"),
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
