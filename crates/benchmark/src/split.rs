//! The fixed split of the shared data into a tuning half and a report half (docs/PROTOCOL.md):
//! constants are chosen on the tuning half only, and every table reports the two halves apart.
//!
//! - FAUST (`tr_reg_NNN`): shapes 000–024 tune, 025–049 report (persons 0–1 and half of
//!   person 2 against the other half and persons 3–4).
//! - TOSCA: the classes `cat` and `horse` tune; every other class (`centaur`, `wolf`, and any
//!   class not named here: `david`, `michael`, `victoria`, `dog`, `gorilla`, …) reports.
//!
//! A pair tunes only when both its shapes do; a pair with one report shape is a report pair.

/// Which half of the split a shape or pair is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Half {
    /// Constants may be chosen on it.
    Tuning,
    /// Held out: reported, never tuned on.
    Report,
}

impl Half {
    /// "tuning" or "report".
    pub fn name(self) -> &'static str {
        match self {
            Half::Tuning => "tuning",
            Half::Report => "report",
        }
    }
}

/// FAUST shapes below this index tune.
const FAUST_TUNING_BELOW: u32 = 25;

/// TOSCA classes that tune.
const TOSCA_TUNING_CLASSES: [&str; 2] = ["cat", "horse"];

/// The half of shape `name`.
pub fn shape_half(name: &str) -> Half {
    if let Some(index) = name.strip_prefix("tr_reg_") {
        return match index.parse::<u32>() {
            Ok(i) if i < FAUST_TUNING_BELOW => Half::Tuning,
            _ => Half::Report,
        };
    }
    let class = super::pairs::class_of(name);
    if TOSCA_TUNING_CLASSES.contains(&class.as_str()) {
        Half::Tuning
    } else {
        Half::Report
    }
}

/// The half of the pair (a, b): tuning only when both shapes tune.
pub fn pair_half(a: &str, b: &str) -> Half {
    shape_half(a).max(shape_half(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_split_is_fixed() {
        assert_eq!(shape_half("tr_reg_000"), Half::Tuning);
        assert_eq!(shape_half("tr_reg_024"), Half::Tuning);
        assert_eq!(shape_half("tr_reg_025"), Half::Report);
        assert_eq!(shape_half("tr_reg_049"), Half::Report);
        assert_eq!(shape_half("cat10"), Half::Tuning);
        assert_eq!(shape_half("horse0"), Half::Tuning);
        assert_eq!(shape_half("centaur3"), Half::Report);
        assert_eq!(shape_half("wolf1"), Half::Report);
        assert_eq!(shape_half("michael4"), Half::Report);
        assert_eq!(pair_half("tr_reg_020", "tr_reg_024"), Half::Tuning);
        assert_eq!(pair_half("tr_reg_020", "tr_reg_027"), Half::Report);
        assert_eq!(pair_half("cat0", "cat1"), Half::Tuning);
    }
}
