//! How an error is printed: [`chain`] (an error with its causes, each said once). The exit codes and the
//! classification of errors into them are the CLI's (`crate::cli::exit`, README.md "Exit codes"); the warnings
//! machinery is [`crate::warnings`], the number formatter [`crate::format`] (re-exported here as [`Num`], its old
//! path).

pub use crate::format::Num;

/// An error with its causes, `outer: cause: root`, each cause left out when the text before it already says it
/// (an error whose message quotes its source would otherwise print it twice: `…(os error 2): …(os error 2)`).
pub fn chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.is_empty() {
            out = text;
        } else if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_the_message_already_quotes_is_said_once() {
        #[derive(Debug, thiserror::Error)]
        #[error("{file}: {source}")]
        struct Io {
            file: String,
            source: std::io::Error,
        }
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory (os error 2)");
        let e = anyhow::Error::from(Io { file: "a/ego.csv".into(), source: io }).context("cannot read trip a");
        assert_eq!(chain(&e), "cannot read trip a: a/ego.csv: No such file or directory (os error 2)");
        assert_eq!(format!("{e:#}").matches("os error 2").count(), 2, "what anyhow alone prints");
    }
}
