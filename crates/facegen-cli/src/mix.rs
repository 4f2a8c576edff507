//! The mix options (`--style`, `--expression`, `--geometry` and their `--to-` forms, shared by
//! `export` and `view` in [`MixArgs`]): the weight lists clap parses them into, and the core
//! mixes they describe.

use std::str::FromStr;

use anyhow::Result;
use facegen_core::{Mix, Model};

use crate::cli::MixArgs;

/// Named weights, `NAME=W[,NAME=W...]` on the command line. clap parses the mix options into
/// it ([`FromStr`]), so a malformed list is a usage error naming the option and the bad item.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights(pub Vec<(String, f32)>);

impl FromStr for Weights {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let mut out = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((name, w)) = item.split_once('=') else {
                return Err(format!("'{item}' is not NAME=WEIGHT"));
            };
            let w: f32 = w
                .trim()
                .parse()
                .map_err(|_| format!("weight of '{name}' is not a number: '{w}'"))?;
            out.push((name.trim().to_owned(), w));
        }
        if out.is_empty() {
            return Err("no weights given (expected NAME=WEIGHT[,NAME=WEIGHT...])".into());
        }
        Ok(Self(out))
    }
}

impl MixArgs {
    /// The mix the options describe and, when a `--to-` option is given, the mix reached at the
    /// end of the cycle. Without `--style` / `--expression` (only `view` allows that): the
    /// first person, the first expression type. A transition keeps what it does not change;
    /// after `--to-style` the geometry follows the new style unless `--to-geometry` is given.
    pub fn mixes(&self, model: &Model) -> Result<(Mix, Option<Mix>)> {
        let first = |names: &[String]| vec![(names[0].clone(), 1.0_f32)];
        let given = |w: &Option<Weights>| w.as_ref().map(|w| w.0.clone());
        let style = given(&self.style).unwrap_or_else(|| first(model.persons()));
        let expression = given(&self.expression).unwrap_or_else(|| first(model.expressions()));
        let geometry = given(&self.geometry);
        let from = Mix::from_names(model, &style, &expression, geometry.as_deref())?;
        if self.to_style.is_none() && self.to_expression.is_none() && self.to_geometry.is_none() {
            return Ok((from, None));
        }
        let to_geometry = given(&self.to_geometry).or(if self.to_style.is_some() {
            None
        } else {
            geometry
        });
        let to = Mix::from_names(
            model,
            &given(&self.to_style).unwrap_or(style),
            &given(&self.to_expression).unwrap_or(expression),
            to_geometry.as_deref(),
        )?;
        Ok((from, Some(to)))
    }
}

#[cfg(test)]
mod tests {
    use super::Weights;

    #[test]
    fn parses_lists_and_rejects_malformed_items() {
        let w: Weights = "a=1, b=0.5".parse().unwrap();
        assert_eq!(w.0, vec![("a".into(), 1.0), ("b".into(), 0.5)]);
        assert!("a".parse::<Weights>().unwrap_err().contains("NAME=WEIGHT"));
        assert!(
            "a=x"
                .parse::<Weights>()
                .unwrap_err()
                .contains("not a number")
        );
        assert!("".parse::<Weights>().is_err());
    }
}
