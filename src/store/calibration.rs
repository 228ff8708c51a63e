//! Calibration records of transducers and the ones in force on a frame.
//!
//! A verification of a load cell (ISO 7500-1), an extensometer (ISO 9513)
//! or a stroke transducer is one row of `calibrations`: the transducer (its
//! `serial` from the frame file, the channel and the frame it was entered
//! against), its class, the date it was verified, the date the next one is
//! due and the certificate. Rows are never changed (triggers refuse it): a
//! new verification is a new row. A calibration belongs to the transducer,
//! not to the frame: the one in force for a frame's channel on a day is the
//! newest, verified on or before that day (the highest id among equal
//! dates), of the transducer with that channel's serial. It is `overdue`
//! when its due date is before that day, and a channel without one is
//! `missing`. Each test stores what was in force when it ran
//! (`test_calibrations`, with the serial), so a later entry changes no record.
//!
//! Rows entered before calibrations named their transducer (db/0012: serial
//! '') count as calibrations of esh-thesis's transducers: until frames were
//! files every test ran on that frame, the only machine the code knew, so
//! that is the transducer they were verifications of.

use chrono::NaiveDate;

use super::*;

/// The channels that can carry a calibration.
pub const CHANNELS: [&str; 3] = ["load", "strain", "stroke"];

/// Parses `YYYY-MM-DD`.
pub fn parse_date(s: &str) -> Option<NaiveDate> {
    NaiveDate::parse_from_str(s.trim(), "%Y-%m-%d").ok()
}

/// Today's date, UTC.
pub fn today() -> NaiveDate {
    chrono::Utc::now().date_naive()
}

/// One verification record (a row of `calibrations`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// Row id.
    pub id: i64,
    /// `load`, `strain` or `stroke`.
    pub channel: String,
    /// The frame it was entered against (its id); '' before db/0012.
    pub frame: String,
    /// The transducer's serial; '' before db/0012 (esh-thesis's: module doc).
    pub serial: String,
    /// Class (ISO 7500-1: 0.5, 1, 2, 3; ISO 9513: 0.2, 0.5, 1, 2).
    pub class: f64,
    /// Verified on, `YYYY-MM-DD`.
    pub verified: String,
    /// Next verification due, `YYYY-MM-DD`.
    pub due: String,
    /// Certificate (number, laboratory).
    pub certificate: String,
    /// Who entered it.
    pub operator: String,
    /// When it was entered, UTC ISO-8601.
    pub created: String,
}

/// A new verification record, as given to [`Store::add_calibration`].
#[derive(Debug, Clone, PartialEq)]
pub struct NewCalibration {
    /// `load`, `strain` or `stroke`.
    pub channel: String,
    /// The frame it is entered against (its id).
    pub frame: String,
    /// The transducer's serial (the channel's `serial` in the frame file).
    pub serial: String,
    /// Class.
    pub class: f64,
    /// Verified on, `YYYY-MM-DD`.
    pub verified: String,
    /// Due on, `YYYY-MM-DD`.
    pub due: String,
    /// Certificate text.
    pub certificate: String,
    /// Who enters it.
    pub operator: String,
}

impl Calibration {
    /// The serial of the transducer it is a verification of: its own, or
    /// for a row from before db/0012 esh-thesis's `thesis` serial of its
    /// channel (module doc).
    pub fn transducer<'a>(&'a self, thesis: &'a crate::frame::Frame) -> &'a str {
        if self.serial.is_empty() {
            thesis
                .channel(&self.channel)
                .map_or("", |c| c.serial.as_str())
        } else {
            &self.serial
        }
    }
}

impl NewCalibration {
    /// Checks the record; the error names the field and what is allowed.
    pub fn check(&self) -> std::result::Result<(), String> {
        if !CHANNELS.contains(&self.channel.as_str()) {
            return Err(format!(
                "--channel: {:?} is not a channel (expected load, strain or stroke)",
                self.channel
            ));
        }
        if self.serial.trim().is_empty() {
            return Err(
                "--serial: empty (expected the transducer's serial, the channel's `serial` in the frame file)"
                    .into(),
            );
        }
        if !(self.class.is_finite() && self.class > 0.0 && self.class <= 10.0) {
            return Err(format!(
                "--class: {} is not a class (expected a number such as 0.5, 1, 2 or 3)",
                self.class
            ));
        }
        let verified = parse_date(&self.verified).ok_or_else(|| {
            format!(
                "--verified: {:?} is not a date (expected YYYY-MM-DD)",
                self.verified
            )
        })?;
        let due = parse_date(&self.due)
            .ok_or_else(|| format!("--due: {:?} is not a date (expected YYYY-MM-DD)", self.due))?;
        if due < verified {
            return Err(format!(
                "--due: {} is before --verified {}",
                self.due, self.verified
            ));
        }
        if verified > today() {
            return Err(format!(
                "--verified: {} is in the future (today is {})",
                self.verified,
                today()
            ));
        }
        Ok(())
    }
}

/// The state of a channel's calibration when a test runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InForce {
    /// The channel.
    pub channel: String,
    /// The serial of the frame's transducer on that channel ('' when the
    /// frame has no such channel, or for a test recorded before db/0012).
    pub serial: String,
    /// `ok`, `overdue` or `missing`.
    pub state: String,
    /// The record in force (`None` when missing).
    pub calibration: Option<Calibration>,
    /// When missing: the newest calibration of this channel of another
    /// transducer (to say which one is calibrated); not stored.
    #[serde(skip)]
    pub other: Option<Calibration>,
}

impl InForce {
    /// A warning for a technician, if the state is not `ok`.
    pub fn warning(&self) -> Option<String> {
        match (&self.calibration, self.state.as_str()) {
            (Some(c), "overdue") => Some(format!(
                "calibration of the {} channel is overdue: due {}, verified {} (certificate {:?})",
                c.channel, c.due, c.verified, c.certificate
            )),
            (None, _) => Some(format!(
                "no calibration of the {} channel (transducer {:?}) is on record (servotest calibration add --channel {} ...)",
                self.channel, self.serial, self.channel
            )),
            _ => None,
        }
    }
}

fn calibration_from_row(r: &Row<'_>) -> rusqlite::Result<Calibration> {
    Ok(Calibration {
        id: r.get(0)?,
        channel: r.get(1)?,
        class: r.get(2)?,
        verified: r.get(3)?,
        due: r.get(4)?,
        certificate: r.get(5)?,
        operator: r.get(6)?,
        created: r.get(7)?,
        frame: r.get(8)?,
        serial: r.get(9)?,
    })
}

const CAL_COLUMNS: &str =
    "id, channel, class, verified, due, certificate, operator, created, frame, serial";

impl Store {
    /// Adds a verification record (checked first); returns its id.
    pub fn add_calibration(&mut self, c: &NewCalibration) -> Result<i64> {
        c.check().map_err(StoreError::BadCalibration)?;
        let verified = parse_date(&c.verified).map(|d| d.to_string());
        let due = parse_date(&c.due).map(|d| d.to_string());
        self.write("add calibration", |tx, sql_err| {
            tx.execute(
                "INSERT INTO calibrations (channel, class, verified, due, certificate, operator, \
                 created, frame, serial) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                rusqlite::params![
                    c.channel,
                    c.class,
                    verified,
                    due,
                    c.certificate,
                    c.operator,
                    utc_iso8601(SystemTime::now()),
                    c.frame,
                    c.serial.trim()
                ],
            )
            .map_err(sql_err)?;
            Ok(tx.last_insert_rowid())
        })
    }

    /// Every verification record, oldest entry first.
    pub fn calibrations(&self) -> Result<Vec<Calibration>> {
        self.rows_of(
            "list calibrations",
            &format!(
                "SELECT {CAL_COLUMNS} FROM calibrations WHERE ?1 ORDER BY channel, verified, id"
            ),
            1,
            calibration_from_row,
        )
    }

    /// The calibration in force for each channel of `frame` on `day`.
    pub fn calibrations_in_force(
        &self,
        day: NaiveDate,
        frame: &crate::frame::Frame,
    ) -> Result<Vec<InForce>> {
        let all = self.calibrations()?;
        Ok(in_force(&all, day, frame))
    }

    /// The calibrations in force when test `id` ran, as stored with it.
    pub fn test_calibrations(&self, id: i64) -> Result<Vec<InForce>> {
        self.rows_of(
            "read test calibrations",
            "SELECT channel, state, calibration_id, class, verified, due, certificate, serial \
             FROM test_calibrations WHERE test_id = ?1 ORDER BY channel",
            id,
            |r| {
                let channel: String = r.get(0)?;
                let cal_id: Option<i64> = r.get(2)?;
                let serial: String = r.get(7)?;
                Ok(InForce {
                    channel: channel.clone(),
                    serial: serial.clone(),
                    state: r.get(1)?,
                    other: None,
                    calibration: match cal_id {
                        Some(cid) => Some(Calibration {
                            id: cid,
                            channel,
                            frame: String::new(),
                            serial,
                            class: r.get(3)?,
                            verified: r.get(4)?,
                            due: r.get(5)?,
                            certificate: r.get(6)?,
                            operator: String::new(),
                            created: String::new(),
                        }),
                        None => None,
                    },
                })
            },
        )
    }
}

/// The record in force per channel of `frame` among `all` on `day`: the
/// newest verified by then of the transducer with that channel's serial
/// (module doc; rows without a serial are esh-thesis's).
pub fn in_force(all: &[Calibration], day: NaiveDate, frame: &crate::frame::Frame) -> Vec<InForce> {
    let thesis = crate::frame::thesis_ref();
    let newest = |ch: &str, serial_matches: &dyn Fn(&str) -> bool| {
        all.iter()
            .filter(|c| c.channel == ch && serial_matches(c.transducer(thesis)))
            .filter_map(|c| parse_date(&c.verified).map(|v| (v, c)))
            .filter(|(v, _)| *v <= day)
            .max_by_key(|(v, c)| (*v, c.id))
            .map(|(_, c)| c.clone())
    };
    CHANNELS
        .iter()
        .map(|ch| {
            let serial = frame.channel(ch).map_or("", |c| c.serial.as_str());
            let best = newest(ch, &|s| !serial.is_empty() && s == serial);
            let state = match &best {
                None => "missing",
                Some(c) if parse_date(&c.due).is_none_or(|d| d < day) => "overdue",
                Some(_) => "ok",
            };
            InForce {
                channel: ch.to_string(),
                serial: serial.into(),
                state: state.into(),
                other: best
                    .is_none()
                    .then(|| newest(ch, &|s| s != serial))
                    .flatten(),
                calibration: best,
            }
        })
        .collect()
}

/// The channels a requirement covers: the load cell and the extensometer
/// (ISO 6892-1 asks for both; the stroke transducer only positions).
pub const REQUIRED_CHANNELS: [&str; 2] = ["load", "strain"];

/// Why `list` does not meet a procedure's requirement (`require`: each of
/// [`REQUIRED_CHANNELS`] in force and not overdue; `class`: and of this
/// class or better, that is a class number at most `class`), or `None`.
pub fn unmet(list: &[InForce], require: bool, class: Option<f64>) -> Option<String> {
    if !require && class.is_none() {
        return None;
    }
    let mut why = Vec::new();
    for ch in REQUIRED_CHANNELS {
        match list.iter().find(|f| f.channel == ch) {
            Some(InForce {
                calibration: Some(c),
                state,
                ..
            }) => {
                if state == "overdue" {
                    why.push(format!("the {ch} calibration was due {}", c.due));
                }
                if let Some(need) = class
                    && c.class > need
                {
                    why.push(format!(
                        "the {ch} channel is class {} but class {need} or better is required",
                        c.class
                    ));
                }
            }
            Some(InForce {
                other: Some(o),
                serial,
                ..
            }) => {
                why.push(format!(
                    "its {ch} channel is transducer {serial:?}, but the {ch} calibration on record (id {}) is of transducer {:?}",
                    o.id,
                    o.transducer(crate::frame::thesis_ref())
                ));
            }
            _ => why.push(format!("no {ch} calibration is on record")),
        }
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// Warnings for a run: each required channel missing or overdue, and an
/// overdue stroke calibration.
pub fn warnings(list: &[InForce]) -> Vec<String> {
    list.iter()
        .filter(|f| REQUIRED_CHANNELS.contains(&f.channel.as_str()) || f.state == "overdue")
        .filter_map(InForce::warning)
        .collect()
}

/// Inserts the calibrations in force for test `id` inside `tx`.
pub(super) fn store_in_force(
    tx: &rusqlite::Transaction<'_>,
    id: i64,
    list: &[InForce],
) -> rusqlite::Result<()> {
    let mut ins = tx.prepare_cached(
        "INSERT INTO test_calibrations (test_id, channel, calibration_id, class, verified, due, \
         certificate, state, serial) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
    )?;
    for f in list {
        let c = f.calibration.as_ref();
        ins.execute(rusqlite::params![
            id,
            f.channel,
            c.map(|c| c.id),
            c.map(|c| c.class),
            c.map(|c| c.verified.clone()),
            c.map(|c| c.due.clone()),
            c.map(|c| c.certificate.clone()),
            f.state,
            f.serial
        ])?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cal(id: i64, channel: &str, verified: &str, due: &str) -> Calibration {
        Calibration {
            id,
            channel: channel.into(),
            frame: String::new(),
            serial: String::new(),
            class: 1.0,
            verified: verified.into(),
            due: due.into(),
            certificate: String::new(),
            operator: String::new(),
            created: String::new(),
        }
    }

    #[test]
    fn newest_verified_on_or_before_the_day_is_in_force() {
        let day = parse_date("2026-06-01").unwrap();
        let all = [
            cal(1, "load", "2025-01-10", "2026-01-10"),
            cal(2, "load", "2026-01-05", "2027-01-05"),
            cal(3, "load", "2026-07-01", "2027-07-01"), // after the day
            cal(4, "strain", "2025-03-01", "2026-03-01"),
        ];
        let thesis = crate::frame::thesis();
        let f = in_force(&all, day, &thesis);
        assert_eq!(f[0].calibration.as_ref().map(|c| c.id), Some(2));
        assert_eq!(f[0].state, "ok");
        assert_eq!(f[1].state, "overdue");
        assert_eq!(
            (f[2].state.as_str(), f[2].calibration.is_none()),
            ("missing", true)
        );
        // Due on the day itself is still in force.
        let due_today = in_force(&[cal(5, "load", "2025-06-01", "2026-06-01")], day, &thesis);
        assert_eq!(due_today[0].state, "ok");
    }

    #[test]
    fn a_calibration_counts_for_its_transducer_only() {
        let day = parse_date("2026-06-01").unwrap();
        let thesis = crate::frame::thesis();
        let mut other = thesis.clone();
        other.id = "other".into();
        if let Some(c) = other.channels.get_mut("load") {
            c.serial = "LC-2".into();
        }
        let mut lc2 = cal(2, "load", "2026-01-05", "2027-01-05");
        lc2.serial = "LC-2".into();
        // Row 1 is from before serials: esh-thesis's load cell.
        let all = [cal(1, "load", "2026-01-01", "2027-01-01"), lc2];
        let on_thesis = in_force(&all, day, &thesis);
        assert_eq!(on_thesis[0].calibration.as_ref().map(|c| c.id), Some(1));
        assert_eq!(on_thesis[0].serial, "esh-thesis-load-cell-0");
        let on_other = in_force(&all, day, &other);
        assert_eq!(on_other[0].calibration.as_ref().map(|c| c.id), Some(2));
        let only_old = in_force(&all[..1], day, &other);
        assert_eq!(only_old[0].state, "missing");
        assert_eq!(only_old[0].other.as_ref().map(|c| c.id), Some(1));
        let why = unmet(&only_old, true, None).unwrap();
        assert!(
            why.contains("\"LC-2\"") && why.contains("\"esh-thesis-load-cell-0\""),
            "{why}"
        );
    }
}
