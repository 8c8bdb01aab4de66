//! Parsing of joint vectors and other numeric command-line values.

use anyhow::{Result, bail};
use craneplan::planning::Planner;

/// Parse `N` comma-separated finite numbers; `what` names the values for messages
/// (e.g. `["q1", …]`).
pub fn parse_vector<const N: usize>(flag: &str, text: &str, names: [&str; N]) -> Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!("{flag}: expected {N} comma-separated numbers ({}), got {}", names.join(","), parts.len());
    }
    let mut out = [0.0; N];
    for (i, (p, name)) in parts.iter().zip(names).enumerate() {
        let v: f64 = p.parse().map_err(|_| anyhow::anyhow!("{flag}: {name} = '{p}' is not a number"))?;
        if !v.is_finite() {
            bail!("{flag}: {name} = {p} is not a finite number");
        }
        out[i] = v;
    }
    Ok(out)
}

/// Clap's parser of a planner name (`vpsto`, `ilqr`, `vpsto-net`, `oc-net`; listed in `--help`).
pub fn planner_parser() -> impl clap::builder::TypedValueParser<Value = Planner> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(Planner::NAMES)
        .map(|s| Planner::from_name(&s).expect("PossibleValuesParser passes only listed names"))
}

pub use craneplan::model::{Q_NAMES, QA_NAMES, QD_NAMES, U_NAMES};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_seven_numbers() {
        let v = parse_vector("--q", "0, 1.5,-2,3e-1,4,5,6", Q_NAMES).unwrap();
        assert_eq!(v, [0.0, 1.5, -2.0, 0.3, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn rejects_wrong_count_nan_and_text_naming_the_value() {
        let e = parse_vector("--q", "1,2,3", Q_NAMES).unwrap_err().to_string();
        assert!(e.contains("expected 7") && e.contains("got 3"), "{e}");
        let e = parse_vector("--q", "0,0,NaN,0,0,0,0", Q_NAMES).unwrap_err().to_string();
        assert!(e.contains("q3") && e.contains("finite"), "{e}");
        let e = parse_vector("--qa", "0,0,0,x,0", QA_NAMES).unwrap_err().to_string();
        assert!(e.contains("q4") && e.contains("'x'"), "{e}");
    }
}
