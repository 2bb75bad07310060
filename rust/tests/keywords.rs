//! The keyword table: `describe` then `apply` rebuilds every preset's config; validation
//! enforces exactly the advertised ranges, naming the keyword.

use fishenv_core::error::Error;
use fishenv_core::scenario::keywords::KEYWORDS;
use fishenv_core::scenario::{self, ScenarioConfig};
use fishenv_core::schema::{Kind, Value};

use crate::presets;

fn field(e: &Error) -> &str {
    match e {
        Error::InvalidConfig { field, .. } => field,
        _ => "",
    }
}

#[test]
fn describe_then_apply_rebuilds_every_preset() {
    for preset in presets() {
        let described: Vec<(String, Value)> =
            scenario::describe(&preset).into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        assert!(described.len() >= 20, "{}: {} keywords", preset.name, described.len());
        let rebuilt = scenario::build(&preset.name, described).unwrap();
        assert_eq!(rebuilt, preset, "{}", preset.name);
    }
}

#[test]
fn every_numeric_range_is_enforced_at_both_ends() {
    let mut checked = 0;
    for keyword in KEYWORDS {
        let Kind::Real(range) = keyword.kind else { continue };
        let preset = if keyword.track_field.is_some() { "RandomTrack" } else { "Track" };
        let outside = [
            if range.low_inclusive {
                range.low - range.low.abs().max(1.0) * 1e-9
            } else {
                range.low
            },
            if range.high_inclusive { range.high * (1.0 + 1e-9) } else { range.high },
        ];
        for x in outside {
            let e = scenario::build(preset, vec![(keyword.name.to_string(), Value::Real(x))])
                .unwrap_err();
            assert_eq!(field(&e), keyword.name, "{e}");
        }
        let mut config = ScenarioConfig::preset(preset).unwrap();
        scenario::apply(&mut config, vec![(keyword.name.to_string(), Value::Real(range.high))])
            .unwrap();
        assert_eq!(keyword.get(&config), Some(Value::Real(range.high)));
        checked += 1;
    }
    assert!(checked >= 20, "{checked} real keywords");
}

#[test]
fn unknown_keywords_and_misplaced_ones_name_themselves() {
    let e = scenario::build("Track", vec![("spede".into(), Value::Real(0.3))]).unwrap_err();
    assert_eq!(field(&e), "spede");
    assert!(e.to_string().contains("waypoints"), "lists the accepted keywords: {e}");
    let e = scenario::build("SCurve", vec![("track_extent".into(), Value::Real(4.0))]).unwrap_err();
    assert_eq!(field(&e), "track_extent");
    let e =
        scenario::build("CircleObstacles", vec![("closed".into(), Value::Bool(true))]).unwrap_err();
    assert_eq!(field(&e), "closed");
    let e =
        scenario::build("Track", vec![("max_episode_steps".into(), Value::Int(0))]).unwrap_err();
    assert_eq!(field(&e), "max_episode_steps", "the alias the caller used");
}

#[test]
fn random_track_errors_name_keywords_structurally() {
    // The margin (no keyword) is what a tiny extent runs into: the error names the extent.
    let e = scenario::build("RandomTrack", vec![("track_extent".into(), Value::Real(0.3))])
        .unwrap_err();
    assert_eq!(field(&e), "track_extent", "{e}");
    // A leg that cannot fit the square names both settings.
    let e =
        scenario::build("RandomTrack", vec![("track_segment_length".into(), Value::Real(50.0))])
            .unwrap_err();
    let Error::InvalidConfig { field, related, .. } = &e else { panic!("{e}") };
    assert_eq!(field, "track_segment_length");
    assert_eq!(related, &["track_extent".to_string()]);
    assert!(
        e.to_string().contains("(the settings: `track_segment_length`, `track_extent`)"),
        "{e}"
    );
}

#[test]
fn the_step_limits_two_names_must_agree() {
    let steps = |overrides: Vec<(&str, i64)>| {
        let overrides =
            overrides.into_iter().map(|(k, v)| (k.to_string(), Value::Int(v))).collect();
        scenario::build("SCurve", overrides).map(|c| c.max_episode_steps)
    };
    assert_eq!(steps(vec![("max_episode_steps", 20), ("episode_steps", 20)]), Ok(Some(20)));
    for order in [
        [("max_episode_steps", 20), ("episode_steps", 10)],
        [("episode_steps", 10), ("max_episode_steps", 20)],
    ] {
        let e = steps(order.to_vec()).unwrap_err();
        assert_eq!(field(&e), "episode_steps", "{e}");
        assert!(
            e.to_string().contains("`max_episode_steps`") && e.to_string().contains("20"),
            "{e}"
        );
    }
}
