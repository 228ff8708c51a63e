//! A test spec goes on its frame ([`super::TestSpec::on_frame`]): a
//! legacy volts demand is refused on a frame other than the one its file
//! names (`volts_frame`), and the frame's `[tuning]` tables fill the
//! settings keys the procedure does not give. Precedence: a key the
//! procedure file or `--set` gives, then the frame's tuning, then the
//! built-in default. [`SpecOrigin`] keeps what the file gave for both.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::file::table_after_sets;
use crate::control::McsSettings;
use crate::error::DefinitionError;
use crate::frame::{DEFAULT_FRAME, Frame};
use crate::settings::{Settings, canonical_key};

/// The settings tables a frame's `[tuning]` may fill.
const TUNED: [&str; 4] = ["pi", "mcs", "position", "pdfb"];

/// What a test spec's file (after `--set`) gave, for [`super::TestSpec::on_frame`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SpecOrigin {
    /// The procedure file (errors name it).
    pub file: PathBuf,
    /// The settings keys given, `table.key` with today's key names
    /// (`mcs.adaptation_scale_per_unit` for `mcs.adaptation_scale_per_v`),
    /// and the `[rig]` keys as `rig.KEY`.
    pub given: BTreeSet<String>,
    /// Where a volts demand (`amplitude_v`) is written: its line, or the
    /// `--set` that gave it. `None` without one.
    pub volts_at: Option<(Option<usize>, Option<String>)>,
}

impl SpecOrigin {
    /// What `text` of `file` gives after `sets`.
    pub fn of(file: &Path, text: &str, sets: &[String]) -> SpecOrigin {
        let table = table_after_sets(text, sets);
        let given = TUNED
            .iter()
            .filter_map(|t| Some((t, table.get(*t)?.as_table()?)))
            .flat_map(|(t, keys)| {
                keys.keys().map(move |k| {
                    let k = if *t == McsSettings::TABLE {
                        canonical_key::<McsSettings>(k)
                    } else {
                        k
                    };
                    format!("{t}.{k}")
                })
            })
            .chain(
                table
                    .get("rig")
                    .and_then(|r| r.as_table())
                    .into_iter()
                    .flat_map(|r| r.keys().map(|k| format!("rig.{k}"))),
            )
            .collect();
        let volts_at = table.contains_key("amplitude_v").then(|| {
            let set = sets.iter().rev().find(|s| {
                s.split_once('=')
                    .is_some_and(|(k, _)| k.trim() == "amplitude_v")
            });
            match set {
                Some(s) => (None, Some(s.clone())),
                None => (crate::error::line_of_key(text, "amplitude_v"), None),
            }
        });
        SpecOrigin {
            file: file.to_path_buf(),
            given,
            volts_at,
        }
    }
}

/// Refuses a volts demand of a spec from `origin` written for
/// `volts_frame` (default `esh-thesis`) on `frame`, another frame: its
/// volts are that frame's load channel's, not this one's.
pub(super) fn refuse_foreign_volts(
    origin: &SpecOrigin,
    volts_frame: Option<&str>,
    frame: &Frame,
) -> Result<(), DefinitionError> {
    let Some((line, set)) = &origin.volts_at else {
        return Ok(());
    };
    let written_for = volts_frame.unwrap_or(DEFAULT_FRAME);
    if written_for == frame.id {
        return Ok(());
    }
    let by = set
        .as_ref()
        .map(|s| format!(" (set by --set {s})"))
        .unwrap_or_default();
    Err(DefinitionError {
        file: origin.file.clone(),
        line: *line,
        field: Some("amplitude_v".into()),
        message: format!(
            "is in the load volts of frame `{written_for}` (volts_frame{}), but the test runs on frame `{}`: give the amplitude in engineering units (amplitude_kn, amplitude_mpa){by}",
            if volts_frame.is_none() {
                ", the default"
            } else {
                ""
            },
            frame.id
        ),
    })
}

/// `current` (a procedure's `[NAME]` table) with the keys of the frame's
/// `[tuning.NAME]` (`frame`) that `origin` does not give; `current` itself
/// when the frame gives none. The frame's keys were checked when it loaded.
pub(super) fn tuned<T: Serialize + DeserializeOwned + Clone>(
    name: &str,
    current: &T,
    frame: &toml::Table,
    origin: &SpecOrigin,
) -> Result<T, DefinitionError> {
    let canon = |k: &str| {
        if name == McsSettings::TABLE {
            canonical_key::<McsSettings>(k).to_string()
        } else {
            k.to_string()
        }
    };
    let taken: Vec<(String, &toml::Value)> = frame
        .iter()
        .map(|(k, v)| (canon(k), v))
        .filter(|(k, _)| !origin.given.contains(&format!("{name}.{k}")))
        .collect();
    if taken.is_empty() {
        return Ok(current.clone());
    }
    let bad = |m: String| {
        DefinitionError::other(
            &origin.file,
            format!("the frame's [tuning.{name}] does not apply to [{name}]: {m}"),
        )
    };
    let mut table = match toml::Value::try_from(current) {
        Ok(toml::Value::Table(t)) => t,
        Ok(_) => return Err(bad("not a table".into())),
        Err(e) => return Err(bad(e.to_string())),
    };
    for (k, v) in taken {
        table.insert(k, v.clone());
    }
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| bad(e.message().trim().to_string()))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::super::TestSpec;
    use crate::frame::{Frame, thesis};

    const ESH: &str = include_str!("../../frames/esh-thesis.toml");
    const ELASTIC: &str = include_str!("../../procedures/elastic.toml");
    const STRESS_STRAIN: &str = include_str!("../../procedures/stress-strain.toml");

    fn spec(text: &str, sets: &[&str]) -> TestSpec {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        TestSpec::from_toml(text, Path::new("p.toml"), &sets).expect("valid")
    }

    /// `esh-thesis` under another id with `[tuning.mcs]`'s alpha changed.
    fn frame(id: &str, alpha: &str) -> Frame {
        let text = ESH
            .replace("id = \"esh-thesis\"", &format!("id = \"{id}\""))
            .replace("alpha = 0.01\n", &format!("alpha = {alpha}\n"));
        Frame::from_toml(&text, Path::new("f.toml")).expect("valid frame")
    }

    /// Every volts amplitude the shipped files had, as the kN they say
    /// now: the same double both ways at the thesis's 5 kN/V.
    #[test]
    fn the_converted_amplitudes_are_the_same_doubles() {
        for (v, kn) in [(0.9, 4.5), (0.8, 4.0), (1.5, 7.5), (2.0, 10.0)] {
            assert_eq!(kn / 5.0, v, "{kn} kN");
            assert_eq!(v * 5.0, kn, "{v} V");
        }
    }

    /// A volts demand runs on its own frame and is refused, with its file,
    /// line and field, on another.
    #[test]
    fn volts_are_refused_on_another_frame() {
        let text = ELASTIC.replace("amplitude_kn = 4.5", "amplitude_v = 0.9");
        let mut s = spec(&text, &[]);
        s.clone().on_frame(&thesis()).expect("its own frame");
        let e = s.on_frame(&frame("other", "0.01")).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("amplitude_v"), "{e}");
        assert_eq!(e.line, Some(8), "{e}");
        assert!(e.message.contains("`esh-thesis`") && e.message.contains("`other`"));
        // Naming the frame makes it that frame's volts.
        let named = text.replace(
            "amplitude_v = 0.9",
            "amplitude_v = 0.9\nvolts_frame = \"other\"",
        );
        spec(&named, &[])
            .on_frame(&frame("other", "0.01"))
            .expect("named");
        // An amplitude in kN runs anywhere.
        spec(ELASTIC, &[])
            .on_frame(&frame("other", "0.01"))
            .expect("kN");
    }

    /// `--set amplitude_kn=...` replaces the file's volts (and its
    /// volts_frame); `--set amplitude_v=...` replaces its kN.
    #[test]
    fn a_set_amplitude_replaces_the_files() {
        let text = ELASTIC.replace(
            "amplitude_kn = 4.5",
            "amplitude_v = 0.9\nvolts_frame = \"x\"",
        );
        let mut s = spec(&text, &["amplitude_kn=4"]);
        s.on_frame(&frame("other", "0.01"))
            .expect("kN runs anywhere");
        let f = s.to_file();
        assert_eq!(
            (f.amplitude_kn, f.amplitude_v, f.volts_frame),
            (Some(4.0), None, None)
        );
        let f = spec(ELASTIC, &["amplitude_v=0.8"]).to_file();
        assert_eq!((f.amplitude_kn, f.amplitude_v), (None, Some(0.8)));
    }

    /// A key the procedure gives wins over the frame's; the frame's wins
    /// over the default; an old alias counts as given.
    #[test]
    fn the_frames_tuning_fills_what_the_procedure_leaves_out() {
        let f = frame("other", "0.02");
        // stress-strain gives no alpha: the frame's.
        let mut s = spec(STRESS_STRAIN, &[]);
        assert_eq!(s.mcs.alpha, 0.01);
        s.on_frame(&f).unwrap();
        assert_eq!(s.mcs.alpha, 0.02);
        assert_eq!(s.to_file().mcs.alpha, 0.02, "the snapshot shows it");
        // elastic gives alpha = 0.01: its own.
        let mut s = spec(ELASTIC, &[]);
        s.on_frame(&f).unwrap();
        assert_eq!(s.mcs.alpha, 0.01);
        // --set wins too, and an alias is the key it stands for.
        let mut s = spec(
            STRESS_STRAIN,
            &["mcs.alpha=0.03", "mcs.adaptation_scale_per_v=40"],
        );
        s.on_frame(&f).unwrap();
        assert_eq!((s.mcs.alpha, s.mcs.adaptation_scale_per_unit), (0.03, 40.0));
        // On the thesis's frame nothing changes: its tuning is the defaults.
        let mut s = spec(STRESS_STRAIN, &[]);
        let before = s.clone();
        s.on_frame(&thesis()).unwrap();
        assert_eq!(
            (s.mcs, s.pi, s.position),
            (before.mcs, before.pi, before.position)
        );
    }

    /// The frame's tuning is checked by the settings' own checks when the
    /// frame loads (file, line, field), and with the procedure's interval
    /// when a test goes on it.
    #[test]
    fn a_frames_tuning_is_checked() {
        let bad = ESH.replace("alpha = 0.01\n", "alpha = -1.0\n");
        let e = Frame::from_toml(&bad, Path::new("f.toml")).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("tuning.mcs.alpha"), "{e}");
        let line = bad.lines().position(|l| l == "alpha = -1.0").unwrap() + 1;
        assert_eq!(e.line, Some(line), "{e}");
        let unknown = ESH.replace("alpha = 0.01\n", "alpha = 0.01\nwobble = 1\n");
        let e = Frame::from_toml(&unknown, Path::new("f.toml")).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("tuning.mcs.wobble"), "{e}");
        // t_s of 30 ms passes on a 20 ms frame's own check (two intervals is
        // 40 ms: no), so use a 10 ms frame and a 20 ms procedure.
        let fast = ESH
            .replace("interval_s = 0.02\n", "interval_s = 0.01\n")
            .replace("ts_s = 0.35\n", "ts_s = 0.03\n");
        let f = Frame::from_toml(&fast, Path::new("f.toml")).expect("valid at 10 ms");
        let e = spec(STRESS_STRAIN, &[]).on_frame(&f).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("mcs.ts_s"), "{e}");
        assert!(e.message.contains("[tuning]"), "{e}");
    }
}
