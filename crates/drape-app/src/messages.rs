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
    /// When it was first on screen (None: not yet; its lifetime counts from then, so a
    /// notice posted before a slow first frame is still seen).
    pub shown: Option<Instant>,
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
        self.list.push(Message { level, text, shown: None });
        if self.list.len() > 6 {
            self.list.remove(0);
        }
    }

    /// Drops expired information; called once a frame, before the notices are drawn.
    pub fn expire(&mut self) {
        self.expire_at(Instant::now());
    }

    /// [`Self::expire`] at time `now`: information lives [`INFO_LIFETIME`] from the first
    /// frame that shows it.
    fn expire_at(&mut self, now: Instant) {
        self.list.retain_mut(|m| m.level == Level::Error || now.duration_since(*m.shown.get_or_insert(now)) < INFO_LIFETIME);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn information_lives_from_the_first_frame_that_shows_it() {
        let mut messages = Messages::default();
        let posted = Instant::now();
        messages.info("Opened \"Flag in wind\"");
        messages.error("bad.toml:2:1: `cloth.mass`: must be greater than 0");
        // A first frame 10 s after the notice was posted (a slow start) still shows it.
        messages.expire_at(posted + Duration::from_secs(10));
        assert_eq!(messages.list.len(), 2);
        messages.expire_at(posted + Duration::from_secs(14));
        assert_eq!(messages.list.len(), 2);
        messages.expire_at(posted + Duration::from_secs(16));
        assert_eq!(messages.list.len(), 1, "the information expired 5 s after it was first shown, the error stays");
        assert_eq!(messages.list[0].level, Level::Error);
    }
}
