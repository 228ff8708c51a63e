//! Connecting to the central PostgreSQL: the URL and its redaction, the
//! password from the URL, `PGPASSWORD` or `~/.pgpass`, TLS through rustls
//! where the server offers it, and the central migrations with the refusal
//! of a newer schema.

use std::time::Duration;

use postgres::config::{Host, SslMode as PgSslMode};
use postgres::{Client, Config, NoTls};

use super::CentralError;
use super::tls::{SslMode, TlsSettings};

/// The central migrations, in order: entry `i` brings the schema to version `i + 1`.
const MIGRATIONS: &[&str] = &[
    include_str!("../../../db/postgres/0001_central.sql"),
    include_str!("../../../db/postgres/0002_calibrations_fast_samples.sql"),
    include_str!("../../../db/postgres/0003_sample_chunks.sql"),
    include_str!("../../../db/postgres/0004_test_series.sql"),
    include_str!("../../../db/postgres/0005_rainflow.sql"),
    include_str!("../../../db/postgres/0006_frames.sql"),
];

/// The central schema version this build creates and understands.
pub const CENTRAL_SCHEMA_VERSION: i32 = MIGRATIONS.len() as i32;

/// How long a connection attempt waits for the server.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// Key of the advisory lock that serialises migrations of one database.
const MIGRATION_LOCK: i64 = 0x5352_5654_0000_0001;

/// True when `s` names a PostgreSQL server rather than a SQLite file.
pub fn is_central_url(s: &str) -> bool {
    s.starts_with("postgresql://") || s.starts_with("postgres://")
}

/// `url` with its password replaced by `***`: the user info of the URL
/// (`user:secret@`) and any `password=` parameter. Every message of this
/// module names the server by this form only.
pub fn redact_url(url: &str) -> String {
    let mut out = url.to_string();
    if let Some(scheme_end) = out.find("://") {
        let rest_start = scheme_end + 3;
        let authority_end = out[rest_start..]
            .find(['/', '?'])
            .map_or(out.len(), |i| rest_start + i);
        if let Some(at) = out[rest_start..authority_end].rfind('@') {
            let userinfo = &out[rest_start..rest_start + at];
            if let Some(colon) = userinfo.find(':') {
                let start = rest_start + colon + 1;
                out.replace_range(start..rest_start + at, "***");
            }
        }
    }
    // password=... as a query parameter or a key=value pair.
    let lower = out.to_ascii_lowercase();
    if let Some(p) = lower.find("password=") {
        let start = p + "password=".len();
        let end = out[start..]
            .find(['&', ' '])
            .map_or(out.len(), |i| start + i);
        out.replace_range(start..end, "***");
    }
    out
}

/// The password for `cfg` from `PGPASSWORD` or the pgpass file
/// (`PGPASSFILE`, else `~/.pgpass`: lines `host:port:database:user:password`,
/// `*` matching anything), when the URL gives none.
fn password_from_environment(cfg: &Config) -> Option<String> {
    if let Ok(p) = std::env::var("PGPASSWORD")
        && !p.is_empty()
    {
        return Some(p);
    }
    let file = std::env::var_os("PGPASSFILE")
        .map(std::path::PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| std::path::Path::new(&h).join(".pgpass")))?;
    let text = std::fs::read_to_string(file).ok()?;
    let host = match cfg.get_hosts().first() {
        Some(Host::Tcp(h)) => h.clone(),
        _ => "localhost".into(),
    };
    let port = cfg.get_ports().first().copied().unwrap_or(5432).to_string();
    let db = cfg
        .get_dbname()
        .or(cfg.get_user())
        .unwrap_or("")
        .to_string();
    let user = cfg.get_user().unwrap_or("").to_string();
    pgpass_lookup(&text, [&host, &port, &db, &user])
}

/// The password of the first line of a pgpass file matching `want`
/// (host, port, database, user); `\:` and `\\` are escapes.
fn pgpass_lookup(text: &str, want: [&str; 4]) -> Option<String> {
    for line in text.lines() {
        if line.trim_start().starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let mut fields = Vec::new();
        let mut cur = String::new();
        let mut chars = line.chars();
        while let Some(c) = chars.next() {
            match c {
                '\\' => cur.extend(chars.next()),
                ':' if fields.len() < 4 => fields.push(std::mem::take(&mut cur)),
                _ => cur.push(c),
            }
        }
        fields.push(cur);
        if fields.len() == 5 && (0..4).all(|i| fields[i] == "*" || fields[i] == want[i]) {
            return fields.pop();
        }
    }
    None
}

/// Opens a connection to `url`
/// (`postgresql://user[:password]@host[:port]/db[?sslmode=...&sslrootcert=...]`),
/// TLS as libpq's `sslmode` (see `tls`: `prefer` by default).
pub fn connect(url: &str) -> Result<Client, CentralError> {
    let shown = redact_url(url);
    let bad_url = |reason: String| CentralError::Url {
        url: shown.clone(),
        reason,
    };
    let (rest, tls) = TlsSettings::take_from_url(url).map_err(bad_url)?;
    let mut cfg: Config = rest
        .parse()
        .map_err(|e: postgres::Error| bad_url(e.to_string()))?;
    if cfg.get_password().is_none()
        && let Some(p) = password_from_environment(&cfg)
    {
        cfg.password(p);
    }
    if cfg.get_application_name().is_none() {
        cfg.application_name("servotest");
    }
    cfg.connect_timeout(CONNECT_TIMEOUT);
    let failed = |source| CentralError::Connect {
        url: shown.clone(),
        source,
    };
    match tls.mode {
        SslMode::Disable => cfg.ssl_mode(PgSslMode::Disable).connect(NoTls),
        SslMode::Allow => {
            // Plain first; TLS only when the server itself refuses it.
            match cfg.ssl_mode(PgSslMode::Disable).connect(NoTls) {
                Err(e) if e.as_db_error().is_some() => {
                    cfg.ssl_mode(PgSslMode::Require).connect(tls.connector()?)
                }
                r => r,
            }
        }
        SslMode::Prefer => cfg.ssl_mode(PgSslMode::Prefer).connect(tls.connector()?),
        SslMode::Require | SslMode::VerifyCa | SslMode::VerifyFull => {
            cfg.ssl_mode(PgSslMode::Require).connect(tls.connector()?)
        }
    }
    .map_err(failed)
}

/// The central schema version found (0: none yet).
fn found_version(client: &mut impl postgres::GenericClient) -> Result<i32, postgres::Error> {
    let exists: bool = client
        .query_one(
            "SELECT to_regclass('servotest_migrations') IS NOT NULL",
            &[],
        )?
        .get(0);
    if !exists {
        return Ok(0);
    }
    let v: Option<i32> = client
        .query_one("SELECT max(version) FROM servotest_migrations", &[])?
        .get(0);
    Ok(v.unwrap_or(0))
}

/// Refuses a central schema newer than this build; returns the version found.
pub fn check_version(client: &mut Client, url: &str) -> Result<i32, CentralError> {
    let found = found_version(client)
        .map_err(|source| CentralError::sql(url, "read schema version", source))?;
    if found > CENTRAL_SCHEMA_VERSION {
        return Err(CentralError::SchemaTooNew {
            url: redact_url(url),
            found,
            supported: CENTRAL_SCHEMA_VERSION,
        });
    }
    Ok(found)
}

/// Applies the pending central migrations in one transaction, under an
/// advisory lock (two frames syncing to a new server at once do not both
/// migrate it). Refuses a newer schema.
pub fn migrate(client: &mut Client, url: &str) -> Result<(), CentralError> {
    if check_version(client, url)? == CENTRAL_SCHEMA_VERSION {
        return Ok(());
    }
    let err = |op| move |source| CentralError::sql(url, op, source);
    let mut tx = client.transaction().map_err(err("begin migration"))?;
    tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
        .map_err(err("lock for migration"))?;
    tx.batch_execute(
        "CREATE TABLE IF NOT EXISTS servotest_migrations (\
         version integer PRIMARY KEY, applied timestamptz NOT NULL DEFAULT now())",
    )
    .map_err(err("create servotest_migrations"))?;
    let current = found_version(&mut tx).map_err(err("read schema version"))?;
    if current > CENTRAL_SCHEMA_VERSION {
        return Err(CentralError::SchemaTooNew {
            url: redact_url(url),
            found: current,
            supported: CENTRAL_SCHEMA_VERSION,
        });
    }
    for version in current + 1..=CENTRAL_SCHEMA_VERSION {
        tx.batch_execute(MIGRATIONS[(version - 1) as usize])
            .map_err(err("apply central migration"))?;
        tx.execute(
            "INSERT INTO servotest_migrations (version) VALUES ($1)",
            &[&version],
        )
        .map_err(err("record central migration"))?;
    }
    tx.commit().map_err(err("commit migration"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redaction_hides_passwords() {
        assert_eq!(
            redact_url("postgresql://lab:s3cr%40t@db.lab:5433/servotest"),
            "postgresql://lab:***@db.lab:5433/servotest"
        );
        assert_eq!(
            redact_url("postgresql://lab@db.lab/servotest?password=hunter2&sslmode=require"),
            "postgresql://lab@db.lab/servotest?password=***&sslmode=require"
        );
        assert_eq!(
            redact_url("postgres://db.lab/servotest"),
            "postgres://db.lab/servotest"
        );
    }

    #[test]
    fn pgpass_lines_match_with_wildcards_and_escapes() {
        let text = "# comment\nother:5432:*:lab:nope\ndb.lab:*:servotest:lab:pa\\:ss\n";
        assert_eq!(
            pgpass_lookup(text, ["db.lab", "5433", "servotest", "lab"]).as_deref(),
            Some("pa:ss")
        );
        assert_eq!(pgpass_lookup(text, ["x", "1", "y", "z"]), None);
    }
}
