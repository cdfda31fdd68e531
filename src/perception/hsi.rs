//! HSI colour space as the paper defines it, and a filter of keep/drop ranges.
//!
//! `I = (R + G + B) / 3`, `S = 1 - min(R, G, B) / I`, `H = θ` when `B <= G` else `360° - θ`,
//! with `θ = arccos(((R - G) + (R - B)) / 2 / sqrt((R - G)² + (R - B)(G - B)))`; R, G, B, I and
//! S in 0..1, H in degrees. Grey (R = G = B) has no hue: H is 0 there.

use crate::model::Cloud;
use serde::{Deserialize, Serialize};

/// A colour in HSI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hsi {
    /// Hue in degrees, 0..360.
    pub hue: f32,
    /// Saturation, 0..1.
    pub saturation: f32,
    /// Intensity, 0..1.
    pub intensity: f32,
}

/// RGB (0..255 each) to HSI.
pub fn hsi_from_rgb(rgb: [u8; 3]) -> Hsi {
    let [r, g, b] = rgb.map(|c| f32::from(c) / 255.0);
    let Hsi {
        saturation,
        intensity,
        ..
    } = hsi_without_hue(rgb);
    let denominator = ((r - g) * (r - g) + (r - b) * (g - b)).sqrt();
    let hue = if denominator <= f32::EPSILON {
        0.0
    } else {
        let cosine = (((r - g) + (r - b)) / 2.0 / denominator).clamp(-1.0, 1.0);
        let theta = cosine.acos().to_degrees();
        if b <= g { theta } else { 360.0 - theta }
    };
    Hsi {
        hue,
        saturation,
        intensity,
    }
}

/// RGB (0..255 each) to saturation and intensity as [`hsi_from_rgb`] computes them, the hue
/// left out (NaN): it costs an arccos, and a filter without hue ranges never reads it.
fn hsi_without_hue(rgb: [u8; 3]) -> Hsi {
    let [r, g, b] = rgb.map(|c| f32::from(c) / 255.0);
    let intensity = (r + g + b) / 3.0;
    let minimum = r.min(g).min(b);
    let saturation = if intensity > 0.0 {
        1.0 - minimum / intensity
    } else {
        0.0
    };
    Hsi {
        hue: f32::NAN,
        saturation,
        intensity,
    }
}

/// What a matching rule does with a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Action {
    Keep,
    Drop,
}

/// A rule: a point matches when its HSI lies in every range the rule gives. A hue range may
/// wrap through 0° (`[330, 20]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsiRule {
    pub name: String,
    pub action: Action,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hue: Option<[f32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation: Option<[f32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intensity: Option<[f32; 2]>,
}

impl HsiRule {
    pub fn matches(&self, colour: Hsi) -> bool {
        let within = |range: Option<[f32; 2]>, value: f32| {
            range.is_none_or(|[low, high]| value >= low && value <= high)
        };
        let hue_matches = self.hue.is_none_or(|[low, high]| {
            if low <= high {
                colour.hue >= low && colour.hue <= high
            } else {
                colour.hue >= low || colour.hue <= high
            }
        });
        hue_matches
            && within(self.saturation, colour.saturation)
            && within(self.intensity, colour.intensity)
    }
}

/// An ordered list of rules: the first rule a point matches decides; a point no rule matches
/// is kept. Points without colour are kept untouched (and the result says so).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsiFilter {
    #[serde(default, rename = "rule")]
    pub rules: Vec<HsiRule>,
}

impl Default for HsiFilter {
    /// Drops the silver table (bright, almost unsaturated) and the black irrigation tubes
    /// (dark), which depth noise smears into the berries.
    fn default() -> Self {
        HsiFilter {
            rules: vec![
                HsiRule {
                    name: "silver table".to_owned(),
                    action: Action::Drop,
                    hue: None,
                    saturation: Some([0.0, 0.08]),
                    intensity: Some([0.45, 1.0]),
                },
                HsiRule {
                    name: "black tube".to_owned(),
                    action: Action::Drop,
                    hue: None,
                    saturation: None,
                    intensity: Some([0.0, 0.12]),
                },
            ],
        }
    }
}

/// The outcome of filtering a cloud.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterResult {
    /// One flag per point: kept (true) or dropped. Points without a finite position are kept.
    pub kept: Vec<bool>,
    /// Points dropped by each rule, in rule order.
    pub dropped_by_rule: Vec<usize>,
    /// The cloud had no colour, so nothing was filtered.
    pub colourless: bool,
}

impl FilterResult {
    pub fn dropped(&self) -> usize {
        self.dropped_by_rule.iter().sum()
    }
}

/// Why an HSI filter cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HsiError {
    /// The TOML does not parse as `[[rule]]` tables.
    #[error("{}", .0.message().trim())]
    Toml(#[source] toml::de::Error),
    /// A range outside 0..360 (hue) or 0..1 (saturation, intensity), or not finite.
    #[error("rule `{rule}`: {what} [{low}, {high}] is not within 0..{limit}")]
    OutOfRange {
        rule: String,
        what: &'static str,
        low: f32,
        high: f32,
        limit: f32,
    },
    /// A saturation or intensity range whose low end is above its high end.
    #[error("rule `{rule}`: {what} [{low}, {high}]: low must not exceed high")]
    Reversed {
        rule: String,
        what: &'static str,
        low: f32,
        high: f32,
    },
}

impl HsiFilter {
    /// A filter from TOML (`[[rule]]` tables), checked by [`HsiFilter::validate`].
    pub fn from_toml_str(text: &str) -> Result<HsiFilter, HsiError> {
        let filter: HsiFilter = toml::from_str(text).map_err(HsiError::Toml)?;
        filter.validate()?;
        Ok(filter)
    }

    /// Checks every rule's ranges: finite, within 0..360 (hue) or 0..1 (saturation,
    /// intensity), and low not above high (a hue range may wrap through 0°). The one check
    /// the session parser, [`Session::set_hsi_filter`](crate::formats::session::Session) and
    /// the app's panel all use.
    pub fn validate(&self) -> Result<(), HsiError> {
        for rule in &self.rules {
            for (what, range, limit) in [
                ("hue", rule.hue, 360.0),
                ("saturation", rule.saturation, 1.0),
                ("intensity", rule.intensity, 1.0),
            ] {
                let Some([low, high]) = range else { continue };
                if !(low.is_finite() && high.is_finite() && low >= 0.0 && high <= limit) {
                    return Err(HsiError::OutOfRange {
                        rule: rule.name.clone(),
                        what,
                        low,
                        high,
                        limit,
                    });
                }
                if what != "hue" && low > high {
                    return Err(HsiError::Reversed {
                        rule: rule.name.clone(),
                        what,
                        low,
                        high,
                    });
                }
            }
        }
        Ok(())
    }

    /// Which points of `cloud` the filter keeps.
    pub fn apply(&self, cloud: &Cloud) -> FilterResult {
        let mut dropped_by_rule = vec![0; self.rules.len()];
        // The hue (an arccos a point) only for a filter that compares it: the default one
        // does not, and computing it was 11 % of a live frame's time.
        let needs_hue = self.rules.iter().any(|rule| rule.hue.is_some());
        let Some(colours) = &cloud.colours else {
            return FilterResult {
                kept: vec![true; cloud.len()],
                dropped_by_rule,
                colourless: true,
            };
        };
        let kept = colours
            .iter()
            .zip(&cloud.positions)
            .map(|(&rgb, position)| {
                // Points without a position are ignored downstream: keep them, uncounted.
                if !position.iter().all(|v| v.is_finite()) {
                    return true;
                }
                let colour = if needs_hue {
                    hsi_from_rgb(rgb)
                } else {
                    hsi_without_hue(rgb)
                };
                match self.rules.iter().position(|rule| rule.matches(colour)) {
                    Some(index) if self.rules[index].action == Action::Drop => {
                        dropped_by_rule[index] += 1;
                        false
                    }
                    _ => true,
                }
            })
            .collect();
        FilterResult {
            kept,
            dropped_by_rule,
            colourless: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primaries_and_greys_have_the_papers_values() {
        let red = hsi_from_rgb([255, 0, 0]);
        assert!((red.hue - 0.0).abs() < 1e-3 && (red.saturation - 1.0).abs() < 1e-6);
        assert!((red.intensity - 1.0 / 3.0).abs() < 1e-6);
        assert!((hsi_from_rgb([0, 255, 0]).hue - 120.0).abs() < 1e-3);
        assert!((hsi_from_rgb([0, 0, 255]).hue - 240.0).abs() < 1e-3);
        assert!((hsi_from_rgb([255, 0, 255]).hue - 300.0).abs() < 1e-3);
        let grey = hsi_from_rgb([128, 128, 128]);
        assert_eq!((grey.hue, grey.saturation), (0.0, 0.0));
        assert_eq!(hsi_from_rgb([0, 0, 0]).intensity, 0.0);
    }

    /// With or without hue ranges among its rules, a filter keeps and drops each colour as
    /// its rules do on the colour's full HSI (a lattice of colours, steps of 3).
    #[test]
    fn a_filter_decides_every_colour_as_its_rules_on_the_full_hsi() {
        let levels: Vec<u8> = (0..=255).step_by(3).chain([254, 255]).collect();
        let mut colours = Vec::new();
        for &r in &levels {
            for &g in &levels {
                for &b in &levels {
                    colours.push([r, g, b]);
                }
            }
        }
        let cloud = Cloud {
            positions: vec![[0.1, 0.2, 0.3]; colours.len()],
            colours: Some(colours.clone()),
            organized: None,
            frame_id: String::new(),
            timestamp_ns: None,
        };
        let mut with_hue = HsiFilter::default();
        with_hue.rules.push(HsiRule {
            name: "leaf".to_owned(),
            action: Action::Drop,
            hue: Some([70.0, 160.0]),
            saturation: Some([0.2, 1.0]),
            intensity: None,
        });
        for filter in [HsiFilter::default(), with_hue] {
            let result = filter.apply(&cloud);
            let mut dropped_by_rule = vec![0; filter.rules.len()];
            for (colour, kept) in colours.iter().zip(&result.kept) {
                let hsi = hsi_from_rgb(*colour);
                let decided = filter.rules.iter().position(|rule| rule.matches(hsi));
                if let Some(rule) = decided {
                    dropped_by_rule[rule] += 1;
                }
                assert_eq!(*kept, decided.is_none(), "{colour:?}");
            }
            assert_eq!(result.dropped_by_rule, dropped_by_rule);
            assert!(result.dropped() > 1000 && result.dropped() < colours.len() - 1000);
        }
    }

    #[test]
    fn default_filter_drops_table_and_tube_but_not_berries_or_leaves() {
        let cloud = Cloud {
            positions: vec![[0.0; 3]; 5],
            colours: Some(vec![
                [200, 200, 205], // silver table
                [15, 15, 18],    // black tube
                [200, 30, 40],   // ripe berry
                [60, 140, 50],   // leaf
                [230, 230, 190], // unripe white berry: saturated enough to stay
            ]),
            ..Cloud::default()
        };
        let result = HsiFilter::default().apply(&cloud);
        assert_eq!(result.kept, [false, false, true, true, true]);
        assert_eq!(result.dropped_by_rule, [1, 1]);
        let colourless = Cloud {
            positions: vec![[0.0; 3]; 3],
            ..Cloud::default()
        };
        let result = HsiFilter::default().apply(&colourless);
        assert!(result.colourless && result.kept.iter().all(|&k| k));
    }

    #[test]
    fn rules_come_from_toml_and_wrap_hue() {
        let filter = HsiFilter::from_toml_str(
            "[[rule]]\nname = \"red\"\naction = \"keep\"\nhue = [330.0, 25.0]\n\
             [[rule]]\nname = \"rest\"\naction = \"drop\"\n",
        )
        .expect("valid");
        assert!(filter.rules[0].matches(hsi_from_rgb([220, 20, 60])));
        assert!(!filter.rules[0].matches(hsi_from_rgb([20, 200, 60])));
        assert!(HsiFilter::from_toml_str("[[rule]]\nname = \"x\"\naction = \"maybe\"\n").is_err());
        assert!(
            HsiFilter::from_toml_str(
                "[[rule]]\nname = \"x\"\naction = \"drop\"\nsaturation = [0.5, 0.2]\n"
            )
            .is_err()
        );
        assert!(HsiFilter::from_toml_str("colour = 1\n").is_err());
    }
}
