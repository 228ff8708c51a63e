//! The gains an MCS warm start begins from (`mcs.start = "last"`): the final
//! gains of the newest completed MCS test of one procedure and material.

use rusqlite::OptionalExtension;

use super::{Ctx, Result, Store};

/// Final MCS gains of an earlier test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalGains {
    /// The test they were read from.
    pub test_id: i64,
    /// K at the end of that test (K2 is 0 for order 1).
    pub k: [f64; 2],
    /// K_r at the end of that test.
    pub kr: f64,
}

impl Store {
    /// The final gains (`final_gain_k1`, `_k2`, `_kr` results) of the newest
    /// completed MCS test of `procedure` on a specimen of `material`, run
    /// with an order-`order` law; `None` if there is none. A test whose
    /// gains were not finite (stored as NULL) does not count.
    pub fn last_mcs_gains(
        &self,
        procedure: &str,
        material: &str,
        order: u8,
    ) -> Result<Option<FinalGains>> {
        const SQL: &str = "SELECT t.id, k1.value, k2.value, kr.value FROM tests t \
             JOIN results k1 ON k1.test_id = t.id AND k1.name = 'final_gain_k1' \
             LEFT JOIN results k2 ON k2.test_id = t.id AND k2.name = 'final_gain_k2' \
             JOIN results kr ON kr.test_id = t.id AND kr.name = 'final_gain_kr' \
             WHERE t.status = 'completed' AND t.controller = 'mcs' AND t.procedure = ?1 \
               AND json_extract(t.specimen_json, '$.material') = ?2 \
               AND json_extract(t.controller_json, '$.order') = ?3 \
               AND k1.value IS NOT NULL AND kr.value IS NOT NULL \
               AND (?3 = 1 OR k2.value IS NOT NULL) \
             ORDER BY t.id DESC LIMIT 1";
        let op = "reading the last MCS gains";
        let mut stmt = self.conn.prepare_cached(SQL).ctx(self, op)?;
        stmt.query_row(rusqlite::params![procedure, material, order], |r| {
            Ok(FinalGains {
                test_id: r.get(0)?,
                k: [r.get(1)?, r.get::<_, Option<f64>>(2)?.unwrap_or(0.0)],
                kr: r.get(3)?,
            })
        })
        .optional()
        .ctx(self, op)
    }
}
