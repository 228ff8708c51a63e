//! The schema: the numbered migrations in `db/`, embedded at build time
//! and tracked with `PRAGMA user_version`.

use super::*;

/// The migrations, in order: entry `i` brings the schema to version `i + 1`.
pub(super) const MIGRATIONS: &[&str] = &[
    include_str!("../../db/0001_init.sql"),
    include_str!("../../db/0002_cycles.sql"),
    include_str!("../../db/0003_campaigns.sql"),
    include_str!("../../db/0004_events.sql"),
    include_str!("../../db/0005_decimation.sql"),
    include_str!("../../db/0006_identification.sql"),
    include_str!("../../db/0007_integrity.sql"),
    include_str!("../../db/0008_frames.sql"),
    include_str!("../../db/0009_identity_sealed.sql"),
    include_str!("../../db/0010_series.sql"),
    include_str!("../../db/0011_rainflow.sql"),
    include_str!("../../db/0012_frame_definitions.sql"),
];

/// The schema version this build creates and understands (`PRAGMA user_version`).
pub const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// Refuses a database whose schema is newer than this build.
pub(super) fn check_version(conn: &Connection, path: &Path) -> Result<i64> {
    let found: i64 = conn
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .map_err(|source| StoreError::Open {
            path: path.into(),
            source,
        })?;
    if found > SCHEMA_VERSION {
        return Err(StoreError::SchemaTooNew {
            path: path.into(),
            found,
            supported: SCHEMA_VERSION,
        });
    }
    Ok(found)
}

/// Applies the pending migrations in one immediate transaction (so two
/// processes opening a new file at once do not both migrate it).
pub(super) fn migrate(conn: &mut Connection, path: &Path) -> Result<()> {
    let mig_err = |version| {
        move |source| StoreError::Migration {
            path: path.into(),
            version,
            source,
        }
    };
    if check_version(conn, path)? == SCHEMA_VERSION {
        return Ok(());
    }
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(mig_err(SCHEMA_VERSION))?;
    let current = check_version(&tx, path)?;
    for version in current + 1..=SCHEMA_VERSION {
        let sql = MIGRATIONS[(version - 1) as usize];
        tx.execute_batch(sql).map_err(mig_err(version))?;
        tx.pragma_update(None, "user_version", version)
            .map_err(mig_err(version))?;
    }
    tx.commit().map_err(mig_err(SCHEMA_VERSION))
}
