//! TLS to the central store as libpq's `sslmode` documents it, against the
//! test cluster, which `scripts/pg-test-cluster` starts with `ssl = on`
//! and a server certificate (for IP 127.0.0.1 and DNS localhost) signed
//! by a throw-away CA, both made by openssl; the CA's certificate is in
//! the data directory as `servotest-test-ca.crt`. Without openssl the
//! cluster has no TLS and this test says so and passes, except under
//! `CI=true`.

use std::path::Path;
use std::process::Output;

use super::{fresh_db, server};
use crate::common;

/// A file of the server's data directory (superuser `pg_read_file`).
fn server_file(base: &str, name: &str) -> String {
    postgres::Client::connect(base, postgres::NoTls)
        .unwrap()
        .query_one("SELECT pg_read_file($1)", &[&name])
        .unwrap()
        .get(0)
}

/// `servotest sql` with `home` as HOME (no `~/.postgresql/root.crt`) and
/// no libpq TLS variables from the caller's environment.
fn sql(url: &str, home: &Path, q: &str) -> Output {
    common::bin()
        .args(["sql", q, "--csv", "--db", url])
        .env("HOME", home)
        .env_remove("PGSSLMODE")
        .env_remove("PGSSLROOTCERT")
        .output()
        .unwrap()
}

#[test]
fn sslmode_disable_prefer_require_verify_ca_verify_full_as_libpq() {
    let Some(base) = server() else { return };
    let mut admin = postgres::Client::connect(&base, postgres::NoTls).unwrap();
    let ssl: String = admin.query_one("SHOW ssl", &[]).unwrap().get(0);
    if ssl != "on" {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but the test cluster has no TLS: scripts/pg-test-cluster needs openssl"
        );
        eprintln!(
            "note: the test server has ssl = off (no openssl when scripts/pg-test-cluster \
             started it): skipping the TLS test"
        );
        return;
    }
    let url = fresh_db(&base, "tls");
    let dir = tempfile::tempdir().unwrap();
    let ca = dir.path().join("ca.crt");
    std::fs::write(&ca, server_file(&base, "servotest-test-ca.crt")).unwrap();
    // The server's own certificate is no CA: as a root it trusts nothing.
    let not_ca = dir.path().join("server.crt");
    std::fs::write(&not_ca, server_file(&base, "server.crt")).unwrap();
    let frame_db = dir.path().join("f.sqlite");
    super::run(&frame_db, "frame-t", "elastic", "pi", &["cycles=1"]);
    assert_eq!(super::sync_json(&frame_db, &url)["sent"], 1);

    let with = |params: &str| {
        let sep = if url.contains('?') { '&' } else { '?' };
        format!("{url}{sep}{params}")
    };
    // The same server named by a host its certificate is not for; the
    // connection goes to hostaddr.
    let wrong_name = {
        let (scheme, rest) = url.split_once("://").unwrap();
        let (userinfo, hostpart) = rest.split_once('@').unwrap();
        let port_and_db = hostpart.split_once(':').unwrap().1;
        format!("{scheme}://{userinfo}@db.wrong.example:{port_and_db}?hostaddr=127.0.0.1")
    };
    let ca_s = ca.display().to_string();
    let q = "SELECT ssl FROM pg_stat_ssl WHERE pid = pg_backend_pid()";
    let cases: Vec<(String, Option<&str>)> = vec![
        (with("sslmode=disable"), Some("f")),
        // No root certificate: encrypted, the certificate unchecked.
        (url.clone(), Some("t")),
        (with("sslmode=prefer"), Some("t")),
        (with("sslmode=allow"), Some("f")),
        (with("sslmode=require"), Some("t")),
        (
            with(&format!("sslmode=verify-ca&sslrootcert={ca_s}")),
            Some("t"),
        ),
        (
            with(&format!("sslmode=verify-full&sslrootcert={ca_s}")),
            Some("t"),
        ),
        (
            url.replace("@127.0.0.1:", "@localhost:")
                + &format!("?sslmode=verify-full&sslrootcert={ca_s}"),
            Some("t"),
        ),
        (
            format!("{wrong_name}&sslmode=verify-ca&sslrootcert={ca_s}"),
            Some("t"),
        ),
        // Refused: the name, a root that is not the CA, no root at all.
        (
            format!("{wrong_name}&sslmode=verify-full&sslrootcert={ca_s}"),
            None,
        ),
        (
            with(&format!(
                "sslmode=verify-ca&sslrootcert={}",
                not_ca.display()
            )),
            None,
        ),
        (with("sslmode=verify-full"), None),
        (with("sslmode=sometimes"), None),
    ];
    for (u, want) in &cases {
        let o = sql(u, dir.path(), q);
        let shown = servotest::store::redact_url(u);
        match want {
            Some(v) => {
                assert!(
                    o.status.success(),
                    "{shown}: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                assert_eq!(
                    String::from_utf8_lossy(&o.stdout),
                    format!("ssl\n{v}\n"),
                    "{shown}"
                );
            }
            None => assert!(!o.status.success(), "{shown} connected"),
        }
    }
    // A root certificate in ~/.postgresql makes require check the chain.
    let home = dir.path().join("home");
    std::fs::create_dir_all(home.join(".postgresql")).unwrap();
    std::fs::copy(&not_ca, home.join(".postgresql/root.crt")).unwrap();
    assert!(!sql(&with("sslmode=require"), &home, q).status.success());
    std::fs::copy(&ca, home.join(".postgresql/root.crt")).unwrap();
    let o = sql(&with("sslmode=verify-full"), &home, q);
    assert_eq!(String::from_utf8_lossy(&o.stdout), "ssl\nt\n");
}
