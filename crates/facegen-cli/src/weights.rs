//! `NAME=W[,NAME=W...]` weight lists.

use anyhow::{Context, Result, bail};

/// Parses `NAME=W,NAME=W`; `what` names the option in errors.
pub fn parse(what: &str, text: &str) -> Result<Vec<(String, f32)>> {
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let Some((name, w)) = item.split_once('=') else {
            bail!("{what}: '{item}' is not NAME=WEIGHT");
        };
        let w: f32 = w
            .trim()
            .parse()
            .with_context(|| format!("{what}: weight of '{name}' is not a number: '{w}'"))?;
        out.push((name.trim().to_owned(), w));
    }
    if out.is_empty() {
        bail!("{what}: no weights given (expected NAME=WEIGHT[,NAME=WEIGHT...])");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::parse;

    #[test]
    fn parses_lists_and_rejects_malformed_items() {
        let w = parse("--style", "a=1, b=0.5").unwrap();
        assert_eq!(w, vec![("a".into(), 1.0), ("b".into(), 0.5)]);
        assert!(
            parse("--style", "a")
                .unwrap_err()
                .to_string()
                .contains("NAME=WEIGHT")
        );
        assert!(
            parse("--style", "a=x")
                .unwrap_err()
                .to_string()
                .contains("not a number")
        );
        assert!(parse("--style", "").is_err());
    }
}
