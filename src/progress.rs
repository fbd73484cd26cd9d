//! Progress bars on stderr (hidden when stderr is not a terminal).

use indicatif::{ProgressBar, ProgressStyle};
use tabletop_learn::{EpisodeRecord, Observer};

pub fn bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {what} ({{per_sec}}, eta {{eta}}) {{msg}}"
        ))
        .expect("the template is valid")
        .progress_chars("=> "),
    );
    bar
}

/// Advances a bar by one per episode.
pub struct EpisodeBar(pub ProgressBar);

impl Observer for EpisodeBar {
    fn on_episode(&mut self, record: &EpisodeRecord) {
        self.0.inc(1);
        if record.episode.is_multiple_of(50) {
            self.0.set_message(format!("return {:.2}", record.ret));
        }
    }
}
