//! Notices shown to the user: errors stay until dismissed, information fades.

use std::time::Duration;

use web_time::Instant;

/// How serious a notice is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// For information.
    Info,
    /// Something failed.
    Error,
}

/// One notice.
#[derive(Clone, Debug)]
pub struct Message {
    /// Severity.
    pub level: Level,
    /// Text.
    pub text: String,
    /// When it was posted.
    pub at: Instant,
}

/// The notices.
#[derive(Clone, Debug, Default)]
pub struct Messages {
    /// Most recent last.
    pub list: Vec<Message>,
}

const INFO_LIFETIME: Duration = Duration::from_secs(5);

impl Messages {
    /// Posts information.
    pub fn info(&mut self, text: impl Into<String>) {
        self.push(Level::Info, text.into());
    }

    /// Posts an error.
    pub fn error(&mut self, text: impl Into<String>) {
        self.push(Level::Error, text.into());
    }

    fn push(&mut self, level: Level, text: String) {
        if self.list.last().is_some_and(|m| m.text == text) {
            return;
        }
        self.list.push(Message { level, text, at: Instant::now() });
        if self.list.len() > 6 {
            self.list.remove(0);
        }
    }

    /// Drops expired information.
    pub fn expire(&mut self) {
        self.list.retain(|m| m.level == Level::Error || m.at.elapsed() < INFO_LIFETIME);
    }
}
