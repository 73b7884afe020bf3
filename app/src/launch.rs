//! What a start of the workbench opens: the desktop's flags (`crisp_workbench --task pick --tab
//! pip`) and the web page's URL query (`?task=pick&tab=pip`) become one [`Launch`], applied the
//! same way. Links in papers and the browser test use the query.
//!
//! Query keys, each the desktop flag of the same name (`-` may be written `_`): `task`, `tab`
//! (`scene`, `pip`, `curriculum`, `training`), `demo` (an index), `pip-steps` (a count),
//! `compare` (`1`/`true`), `train` (a method; repeatable, or comma-separated), `reset`,
//! `generate` (a demo count), `view` (`top`, `front`, `side`, `3d`).

use crisp::config::Method;
use crisp_env::TaskKind;

use crate::{Tab, WorkbenchApp};

/// What to open at start.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Launch {
    /// Open this task with its bundled demos.
    pub task: Option<TaskKind>,
    /// Open this tab.
    pub tab: Option<Tab>,
    /// Select this demo.
    pub demo: Option<usize>,
    /// Take this many PIP steps once the first parse is there.
    pub pip_steps: usize,
    /// Show both PIP variants side by side.
    pub compare: bool,
    /// Start a small run of each method (the smoke preset, 200 epochs).
    pub train: Vec<Method>,
    /// Start from default settings instead of the saved ones.
    pub reset: bool,
    /// Generate this many demos with the task's expert (*Run expert*).
    pub generate: Option<usize>,
    /// Open this results folder in the Training tab's comparison (native only: the web has no
    /// file system).
    pub results: Option<String>,
    /// Open the Scene tab's and the PIP stepper's scenes in this view.
    pub view: Option<crate::scene_view::ViewChoice>,
}

/// Epochs of a run started by `train` (the desktop's `--train`).
pub const LAUNCH_EPOCHS: usize = 200;

/// Percent-decodes a query component (`+` is a space); a malformed escape stays as written.
fn decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < bytes.len() => {
                let hex = |c: u8| char::from(c).to_digit(16);
                match (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                    (Some(h), Some(l)) => {
                        out.push((h * 16 + l) as u8);
                        i += 2;
                    }
                    _ => out.push(b'%'),
                }
            }
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A yes/no value: `1`, `true`, `yes`, `on` or nothing is yes; `0`, `false`, `no`, `off` is no.
fn flag(key: &str, value: &str) -> Result<bool, String> {
    match value.to_ascii_lowercase().as_str() {
        "" | "1" | "true" | "yes" | "on" => Ok(true),
        "0" | "false" | "no" | "off" => Ok(false),
        other => Err(format!("{key}: expected 1 or 0 (true or false), got `{other}`")),
    }
}

impl Launch {
    /// Parses a URL query (with or without its leading `?`). Every problem is reported, each
    /// naming its key; the keys that parsed are kept, so a page with one bad key still opens.
    pub fn from_query(query: &str) -> (Self, Vec<String>) {
        let mut launch = Self::default();
        let mut errors = Vec::new();
        for pair in query.trim_start_matches('?').split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            let (key, value) = (decode(key).replace('_', "-"), decode(value));
            let result = match key.as_str() {
                "task" => value.parse::<TaskKind>().map(|t| launch.task = Some(t)).map_err(|e| format!("task: {e}")),
                "tab" => value.parse::<Tab>().map(|t| launch.tab = Some(t)),
                "demo" => value.parse::<usize>().map(|d| launch.demo = Some(d)).map_err(|_| format!("demo: expected a demo index, got `{value}`")),
                "pip-steps" => value.parse::<usize>().map(|n| launch.pip_steps = n).map_err(|_| format!("pip-steps: expected a count, got `{value}`")),
                "compare" => flag("compare", &value).map(|b| launch.compare = b),
                "reset" => flag("reset", &value).map(|b| launch.reset = b),
                "generate" => value
                    .parse::<usize>()
                    .ok()
                    .filter(|n| (1..=500).contains(n))
                    .map(|n| launch.generate = Some(n))
                    .ok_or_else(|| format!("generate: expected a demo count 1..=500, got `{value}`")),
                "view" => value.parse().map(|v| launch.view = Some(v)),
                "train" => value.split(',').filter(|m| !m.is_empty()).try_for_each(|m| m.parse::<Method>().map(|m| launch.train.push(m)).map_err(|e| format!("train: {e}"))),
                other => Err(format!("unknown query key `{other}` (known: task, tab, demo, pip-steps, compare, train, reset, generate, view)")),
            };
            if let Err(e) = result {
                errors.push(e);
            }
        }
        (launch, errors)
    }

    /// Opens what it names in `app`: the task, then the tab, the demo, the PIP steps and the
    /// runs. A run that cannot start is an error naming its method; the rest still opens.
    pub fn apply(&self, app: &mut WorkbenchApp) -> Result<(), String> {
        if let Some(t) = self.task {
            app.open_task(t);
        }
        if let Some(t) = self.tab {
            app.open_tab(t);
        }
        if self.demo.is_some() {
            app.select_demo(self.demo);
        }
        app.queue_pip_steps(self.pip_steps);
        if self.compare {
            app.set_pip_compare(true);
        }
        if let Some(n) = self.generate {
            app.run_expert(n);
        }
        if let Some(view) = self.view {
            app.set_view(view);
        }
        if let Some(folder) = &self.results {
            app.compare.open(folder.clone(), None);
        }
        let mut errors = Vec::new();
        for &method in &self.train {
            let config = crisp::config::TrainConfig::smoke().with(|w| {
                w.method = method;
                w.budget.epochs = LAUNCH_EPOCHS;
                w.task.name = app.task();
            });
            if let Err(e) = app.start_run(config) {
                errors.push(format!("train {method}: {e}"));
            }
        }
        if errors.is_empty() { Ok(()) } else { Err(errors.join("; ")) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_query_names_task_tab_demo_steps_and_runs() {
        let (l, errors) = Launch::from_query("?task=pick&tab=pip&demo=3&pip_steps=4&compare=1&train=crisp-irl,bc&train=flat&generate=12&view=3d");
        assert_eq!(l.generate, Some(12));
        assert_eq!(l.view, Some(crate::scene_view::ViewChoice::ThreeD));
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(l.task, Some(TaskKind::Pick));
        assert_eq!(l.tab, Some(Tab::Pip));
        assert_eq!(l.demo, Some(3));
        assert_eq!(l.pip_steps, 4);
        assert!(l.compare && !l.reset);
        assert_eq!(l.train, vec![Method::CrispIrl, Method::Bc, Method::Flat]);
    }

    #[test]
    fn each_bad_key_is_an_error_naming_it_and_the_good_keys_stay() {
        let (l, errors) = Launch::from_query("task=nowhere&tab=pip&demo=x&colour=red&compare=maybe&generate=0&view=iso");
        assert_eq!(l.tab, Some(Tab::Pip));
        assert_eq!(l.task, None);
        assert_eq!(errors.len(), 6, "{errors:?}");
        for (e, key) in errors.iter().zip(["task", "demo", "colour", "compare", "generate", "view"]) {
            assert!(e.contains(key), "{e} names {key}");
        }
    }

    #[test]
    fn escapes_decode_and_an_empty_query_opens_nothing() {
        assert_eq!(decode("maze%2Deasy"), "maze-easy");
        assert_eq!(decode("a+b%"), "a b%");
        assert_eq!(decode("%zz"), "%zz");
        let (l, errors) = Launch::from_query("?task=maze%2Deasy");
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(l.task, Some(TaskKind::MazeEasy));
        assert_eq!(Launch::from_query(""), (Launch::default(), vec![]));
    }
}
