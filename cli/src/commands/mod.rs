//! The subcommands of the `ballbot` CLI, one module each.

pub mod compare;
pub mod flags;
pub mod fmu;
pub mod model;
pub mod node;
pub mod plan;
pub mod remote;
pub mod replay;
pub mod results;
pub mod run;
pub mod swap;
pub mod sweep;

/// The text of `err` as `ballbot` prints it: the message and each cause after a colon, except
/// a cause whose text the message before it already ends with (many messages embed their
/// source, and printing it again would repeat it).
pub fn error_text(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain().map(ToString::to_string) {
        if text.is_empty() {
            text = cause;
        } else if !text.ends_with(&cause) {
            text = format!("{text}: {cause}");
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::error_text;

    #[test]
    fn a_cause_the_message_embeds_is_printed_once() {
        /// An error whose message embeds its source, as `#[error("...: {source}")]` does.
        #[derive(Debug)]
        struct Reading(std::io::Error);
        impl std::fmt::Display for Reading {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "cannot read x: {}", self.0)
            }
        }
        impl std::error::Error for Reading {
            fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
                Some(&self.0)
            }
        }
        let io = || std::io::Error::from(std::io::ErrorKind::NotFound);
        let embedded = anyhow::Error::new(Reading(io()));
        assert_eq!(embedded.chain().count(), 2);
        assert_eq!(error_text(&embedded), "cannot read x: entity not found");
        let wrapped = anyhow::Error::new(io()).context("reading x").context("loading y");
        assert_eq!(error_text(&wrapped), "loading y: reading x: entity not found");
    }
}
