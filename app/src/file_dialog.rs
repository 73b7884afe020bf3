//! Native file dialogs (rfd: the xdg desktop portal over D-Bus, or zenity) on a thread of their
//! own, so the window keeps drawing while the dialog is open. Native only; the web opens files
//! by drag and drop.

use std::path::PathBuf;

use crate::platform::BackgroundJob;

/// An open dialog: poll it each frame until it answers.
#[derive(Debug)]
pub struct PendingDialog {
    job: BackgroundJob<Option<PathBuf>>,
}

/// What a poll found.
#[derive(Debug, PartialEq)]
pub enum DialogAnswer {
    /// Still open.
    Waiting,
    /// A file was chosen.
    Picked(PathBuf),
    /// Closed without a file: cancelled, or no dialog could be shown (no portal, no zenity).
    Nothing,
}

impl PendingDialog {
    /// Opens a "pick one file" dialog for files ending in one of `extensions`.
    pub fn pick(title: &str, filter: &str, extensions: &[&str]) -> Self {
        let dialog = rfd::FileDialog::new().set_title(title).add_filter(filter, extensions).add_filter("any file", &["*"]);
        Self { job: BackgroundJob::spawn("crisp-file-dialog", move || dialog.pick_file()) }
    }

    /// Polls the dialog in `slot`, if any: `Some` once it has answered (the slot is then
    /// cleared); while it waits, asks `ctx` to repaint soon so the answer is seen.
    pub fn settle(slot: &mut Option<Self>, ctx: &egui::Context) -> Option<DialogAnswer> {
        match slot.as_mut()?.poll() {
            DialogAnswer::Waiting => {
                ctx.request_repaint_after(web_time::Duration::from_millis(100));
                None
            }
            answer => {
                *slot = None;
                Some(answer)
            }
        }
    }

    /// Whether the dialog has answered.
    pub fn poll(&mut self) -> DialogAnswer {
        match self.job.poll(web_time::Duration::ZERO) {
            Some(Ok(Some(path))) => DialogAnswer::Picked(path),
            Some(Ok(None) | Err(_)) => DialogAnswer::Nothing,
            None => DialogAnswer::Waiting,
        }
    }
}

/// Shown when a dialog closes with no file, since "cancelled" and "could not open" look alike.
pub const NOTHING_CHOSEN: &str = "no file chosen (if no dialog appeared, this desktop has no xdg-desktop-portal or zenity: type a path or drop the file on the window)";
