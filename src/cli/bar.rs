//! Progress bars on stderr, drawn only when stderr is a terminal (and not
//! `--quiet`): one line, redrawn ten times a second (and at once when a new
//! stage begins) from a [`Progress`] or any other reading, cleared when the
//! work ends. Lines printed while a bar is up go through [`above`], which
//! clears the bar first, so messages and bar never mix.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use futurist::progress::{Progress, Snapshot};

/// Held while drawing; true while a bar is on screen.
static SHOWN: Mutex<bool> = Mutex::new(false);

/// Whether bars are drawn at all.
pub fn enabled(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// Runs `work`, with a bar whose text `line(elapsed seconds)` gives.
pub fn show<T>(quiet: bool, line: impl Fn(f64) -> String + Sync, work: impl FnOnce() -> T) -> T {
    show_keyed(quiet, || 0, line, work)
}

/// As [`show`], and redrawn within 10 ms whenever `key` changes (a new
/// stage), so that a stage shorter than the redraw interval is still shown.
pub fn show_keyed<T>(
    quiet: bool,
    key: impl Fn() -> usize + Sync,
    line: impl Fn(f64) -> String + Sync,
    work: impl FnOnce() -> T,
) -> T {
    if !enabled(quiet) {
        return work();
    }
    let width = std::env::var("COLUMNS")
        .ok()
        .and_then(|c| c.parse::<usize>().ok())
        .unwrap_or(100)
        .max(20);
    let done = AtomicBool::new(false);
    let start = Instant::now();
    std::thread::scope(|s| {
        s.spawn(|| {
            let mut drawn: Option<(usize, Instant)> = None;
            while !done.load(Ordering::Relaxed) {
                let k = key();
                if drawn.is_none_or(|(was, at)| was != k || at.elapsed() >= REDRAW) {
                    let text = line(start.elapsed().as_secs_f64());
                    let text: String = text.chars().take(width - 1).collect();
                    if let Ok(mut shown) = SHOWN.lock() {
                        eprint!("\r\x1b[2K{text}");
                        let _ = std::io::stderr().flush();
                        *shown = true;
                    }
                    drawn = Some((k, Instant::now()));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            if let Ok(mut shown) = SHOWN.lock() {
                eprint!("\r\x1b[2K");
                let _ = std::io::stderr().flush();
                *shown = false;
            }
        });
        let out = work();
        done.store(true, Ordering::Relaxed);
        out
    })
}

/// How often a bar is redrawn.
const REDRAW: Duration = Duration::from_millis(100);

/// Runs `print` (which writes whole lines) with the bar cleared; the bar
/// comes back at its next redraw.
pub fn above(print: impl FnOnce()) {
    match SHOWN.lock() {
        Ok(mut shown) => {
            if *shown {
                eprint!("\r\x1b[2K");
                *shown = false;
            }
            print();
        }
        Err(_) => print(),
    }
}

/// Runs `work` with a fresh [`Progress`] (or `given`, for a caller that
/// shows it itself), shown as a [`stage_line`] bar labelled `label`.
pub fn with_stages<T>(
    quiet: bool,
    label: &str,
    given: Option<&Progress>,
    work: impl FnOnce(&Progress) -> T,
) -> T {
    let own = Progress::new();
    let progress = given.unwrap_or(&own);
    show_keyed(
        quiet,
        || progress.snapshot().index,
        |t| stage_line(label, &progress.snapshot(), t),
        || work(progress),
    )
}

/// `[██████░░░░░░]  42%` for a known fraction; a block sweeping to and fro
/// for an unknown one.
pub fn meter(fraction: Option<f32>, elapsed: f64, cells: usize) -> String {
    match fraction {
        Some(f) => {
            let full = ((f.clamp(0.0, 1.0) * cells as f32).round() as usize).min(cells);
            format!(
                "[{}{}] {:>3}%",
                "█".repeat(full),
                "░".repeat(cells - full),
                (f.clamp(0.0, 1.0) * 100.0).floor() as u32
            )
        }
        None => {
            let span = cells.saturating_sub(3).max(1);
            let k = (elapsed * 10.0) as usize % (2 * span);
            let at = if k < span { k } else { 2 * span - k };
            format!(
                "[{}███{}]     ",
                "░".repeat(at.min(span)),
                "░".repeat(span - at.min(span))
            )
        }
    }
}

/// One sculpture's bar: `sculpting walk.glb  rasterise [████░░] 42%  3.1 s`.
pub fn stage_line(label: &str, s: &Snapshot, elapsed: f64) -> String {
    let stage = if s.stage.is_empty() {
        "starting"
    } else {
        s.stage
    };
    format!(
        "{label}  {stage:<9} {}  {elapsed:.1} s",
        meter(s.fraction, elapsed, 24)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meters_fill_with_the_fraction() {
        assert_eq!(meter(Some(0.5), 0.0, 4), "[██░░]  50%");
        assert_eq!(meter(Some(1.0), 0.0, 4), "[████] 100%");
        assert_eq!(meter(Some(-1.0), 0.0, 4), "[░░░░]   0%");
        // Unknown: the same width, the block moves with time.
        let (a, b) = (meter(None, 0.0, 10), meter(None, 0.3, 10));
        assert_eq!(a.chars().count(), meter(Some(0.5), 0.0, 10).chars().count());
        assert_ne!(a, b);
        let s = Snapshot {
            stage: "rasterise",
            index: 2,
            fraction: Some(0.25),
        };
        assert_eq!(
            stage_line("sculpting walk.glb", &s, 3.12),
            "sculpting walk.glb  rasterise [██████░░░░░░░░░░░░░░░░░░]  25%  3.1 s"
        );
    }
}
