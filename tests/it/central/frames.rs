//! The lab store syncs frames (issue 33, item 7): each distinct frame
//! definition reaches the central `frames` table once, and each central
//! test names its definition by hash (db/postgres/0006).

use std::path::Path;

use super::client;
use crate::common;

/// After the syncs `reports` of the frames' databases to `url`: the central
/// `frames` holds each database's distinct definitions once (their id, hash
/// and exact text as recorded locally), each sync reported the ones it
/// wrote, and every central test links to the definition its local record
/// names.
pub(super) fn each_definition_once_and_linked(url: &str, reports: &[(&Path, &serde_json::Value)]) {
    let mut c = client(url);
    let mut expected: Vec<(String, String, String)> = Vec::new();
    for (db, report) in reports {
        let conn = rusqlite::Connection::open(db).unwrap();
        let mut stmt = conn
            .prepare("SELECT sha256, frame, text FROM frames ORDER BY sha256")
            .unwrap();
        let local: Vec<(String, String, String)> = stmt
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(local.len(), 1, "one frame per database");
        assert_eq!(report["frames_sent"], local.len() as u64, "{report}");
        expected.extend(local);
        let links: Vec<(String, String)> = {
            let mut s = conn
                .prepare(
                    "SELECT i.uuid, tf.frame_sha256 FROM test_identity i \
                     JOIN test_frame tf ON tf.test_id = i.test_id ORDER BY i.test_id",
                )
                .unwrap();
            s.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
                .unwrap()
                .map(Result::unwrap)
                .collect()
        };
        assert_eq!(
            links.len() as i64,
            common::sql1(db, "SELECT count(*) FROM tests")
                .parse::<i64>()
                .unwrap()
        );
        for (uuid, sha) in links {
            let central: Option<String> = c
                .query_one(
                    "SELECT frame_sha256 FROM tests WHERE uuid = $1::text::uuid",
                    &[&uuid],
                )
                .unwrap()
                .get(0);
            assert_eq!(central.as_deref(), Some(sha.as_str()), "test {uuid}");
        }
    }
    expected.sort();
    let central: Vec<(String, String, String)> = c
        .query(
            "SELECT sha256, frame, text FROM frames ORDER BY sha256",
            &[],
        )
        .unwrap()
        .iter()
        .map(|r| (r.get(0), r.get(1), r.get(2)))
        .collect();
    assert_eq!(central, expected);
}
