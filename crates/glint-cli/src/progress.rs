//! A progress bar with ETA and rays/s on a terminal; silent when stderr is not a terminal.

use glint_core::render::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

pub struct RenderProgress {
    bar: ProgressBar,
    start: Instant,
}

impl RenderProgress {
    /// A bar that starts with `label` (such as "frame 12 (3 of 48)"; empty for none).
    pub fn with_label(samples: u64, quiet: bool, label: &str) -> RenderProgress {
        let bar = ProgressBar::with_draw_target(
            Some(samples),
            if quiet || !std::io::stderr().is_terminal() {
                ProgressDrawTarget::hidden()
            } else {
                ProgressDrawTarget::stderr()
            },
        );
        // Braces in the label are the template's: doubled, they print as themselves.
        let label = label.replace('{', "{{").replace('}', "}}");
        let sep = if label.is_empty() { "" } else { " " };
        if let Ok(style) = ProgressStyle::with_template(&format!(
            "{label}{sep}{{spinner}} [{{elapsed_precise}}] {{wide_bar}} {{percent}}% of samples  {{msg}}  ETA {{eta}}"
        )) {
            bar.set_style(style);
        }
        RenderProgress {
            bar,
            start: Instant::now(),
        }
    }

    /// Called from render threads after each row of each pass.
    pub fn update(&self, p: Progress) {
        self.bar.set_position(p.samples_done);
        let secs = self.start.elapsed().as_secs_f64();
        if secs > 0.0 {
            self.bar.set_message(format!(
                "pass {}  {:.2} Mrays/s",
                p.pass + 1,
                p.rays as f64 / secs / 1e6
            ));
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
