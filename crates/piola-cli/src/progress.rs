//! The progress line of `piola run`: frames, simulated time, steps per
//! second and the estimated time left; an indicatif bar on a terminal,
//! plain lines on stderr otherwise (logs, CI), at most one a second.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

const PLAIN_INTERVAL: Duration = Duration::from_secs(1);

pub struct Progress {
    bar: Option<ProgressBar>,
    total: usize,
    frame_period: f64,
    start: Instant,
    last_line: Option<Instant>,
    first_frame: usize,
    first_steps: usize,
}

impl Progress {
    /// Progress over frames `first_frame + 1 ..= total`, `frame_period` s
    /// apart, after `first_steps` steps.
    pub fn new(total: usize, frame_period: f64, first_frame: usize, first_steps: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total as u64);
            if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} frames  {msg}") {
                bar.set_style(style);
            }
            bar.set_position(first_frame as u64);
            bar
        });
        Self {
            bar,
            total,
            frame_period,
            start: Instant::now(),
            last_line: None,
            first_frame,
            first_steps,
        }
    }

    /// Reports that `frame` is done at simulated `time` after `steps` steps in all.
    pub fn frame(&mut self, frame: usize, time: f64, steps: usize) {
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = (steps - self.first_steps) as f64 / elapsed.max(1e-9);
        let done = (frame - self.first_frame) as f64;
        let eta = elapsed / done.max(1.0) * (self.total - frame) as f64;
        let message = format!(
            "t = {} s, {rate:.0} steps/s, ETA {}",
            piola::io::time_text(time, self.frame_period),
            clock(eta)
        );
        match &self.bar {
            Some(bar) => {
                bar.set_position(frame as u64);
                bar.set_message(message);
            }
            None => {
                let due = self.last_line.is_none_or(|t| t.elapsed() >= PLAIN_INTERVAL);
                if due || frame == self.total {
                    eprintln!("frame {frame}/{}, {message}", self.total);
                    self.last_line = Some(Instant::now());
                }
            }
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Seconds as `1h02m03s`, `2m03s` or `3.4s`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0);
    if s < 60.0 {
        return format!("{s:.1}s");
    }
    let whole = s.round() as u64;
    let (h, m, sec) = (whole / 3600, whole / 60 % 60, whole % 60);
    if h > 0 {
        format!("{h}h{m:02}m{sec:02}s")
    } else {
        format!("{m}m{sec:02}s")
    }
}

#[cfg(test)]
mod tests {
    use super::clock;

    #[test]
    fn clock_formats_each_range() {
        assert_eq!(clock(3.44), "3.4s");
        assert_eq!(clock(123.0), "2m03s");
        assert_eq!(clock(3723.0), "1h02m03s");
    }
}
