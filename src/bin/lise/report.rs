//! How an error reads on the terminal: the message and its causes, each said
//! once.
//!
//! The library's errors quote their cause in their own message, so that the
//! app, which shows only the message, loses nothing; the same cause is also
//! their `source()`. Printing the whole chain would then say it twice
//! ("cannot read x.csv: No such file…: No such file…").

use std::error::Error;

/// The error and its causes joined by ": ", leaving out each cause whose text
/// the message so far already holds.
pub fn once(err: &(dyn Error + 'static)) -> String {
    let mut text = err.to_string();
    let mut cause = err.source();
    while let Some(c) = cause {
        let said = c.to_string();
        if !text.contains(&said) {
            text.push_str(": ");
            text.push_str(&said);
        }
        cause = c.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read labels.csv: {source}")]
    struct Quoting {
        source: std::io::Error,
    }

    fn missing() -> std::io::Error {
        std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory")
    }

    #[test]
    fn a_cause_the_message_quotes_is_not_said_again() {
        let err = anyhow::Error::new(Quoting { source: missing() }).context("cannot label the survey");
        assert_eq!(once(err.as_ref()), "cannot label the survey: cannot read labels.csv: No such file or directory");
    }

    #[test]
    fn a_cause_the_message_leaves_out_is_said() {
        let err = Err::<(), _>(missing()).context("cannot open model.lise").unwrap_err();
        assert_eq!(once(err.as_ref()), "cannot open model.lise: No such file or directory");
    }
}
