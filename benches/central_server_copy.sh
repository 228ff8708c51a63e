#!/usr/bin/env bash
# The server side of the central sample transfer (issue 19): the
# server's own binary COPY of 200 000 samples from a file, into the
# layouts compared in docs/performance.md, three runs each (the table
# growing by 200 000 rows a run), with the load average after each run.
#
#   benches/central_server_copy.sh DIR    # DIR: of `scripts/pg-test-cluster start DIR`
#
# Needs psql and a superuser URL in DIR/url (the cluster of
# pg-test-cluster); writes its data files into DIR. Samples: a sine with
# random() noise on every measured column, the gains constant.
set -euo pipefail
dir=${1:?usage: central_server_copy.sh DIR}
url=$(cat "$dir/url")
q() { psql "$url" -q -X -v ON_ERROR_STOP=1 "$@"; }
arrays=""
for c in tick t_s demand_v model_v load_v load_kn stroke_mm strain command_v gain_k1 gain_k2 gain_kr; do
  arrays="$arrays, array_agg($c ORDER BY tick) $c"
done
q -c "DROP TABLE IF EXISTS gen, genc" \
  -c "CREATE TABLE gen AS SELECT '6f1c1d3e-7a4b-4c2d-9e8f-0123456789ab'::uuid AS test_uuid,
        k::bigint AS tick, k * 1e-3::float8 AS t_s, sin(k * 6e-3) AS demand_v,
        0.9 * sin(k * 6e-3) + 1e-3 * random() AS model_v, sin(k * 6e-3) + 2e-3 * random() AS load_v,
        25 * sin(k * 6e-3) + 0.05 * random() AS load_kn, 0.1 * sin(k * 6e-3) + 1e-4 * random() AS stroke_mm,
        1e-3 * sin(k * 6e-3) + 1e-7 * random() AS strain, 0.3 * sin(k * 6e-3) + 1e-3 * random() AS command_v,
        1.0::float8 AS gain_k1, 0.0::float8 AS gain_k2, 0.5::float8 AS gain_kr
      FROM generate_series(0, 199999) k" \
  -c "COPY gen TO '$dir/rows.bin' BINARY" \
  -c "CREATE TABLE genc AS SELECT test_uuid, min(tick) AS first_tick $arrays
      FROM gen GROUP BY test_uuid, tick / 1024" \
  -c "COPY genc TO '$dir/chunks.bin' BINARY" \
  -c "DROP TABLE gen, genc"

rows="test_uuid uuid NOT NULL, tick bigint NOT NULL, t_s float8, demand_v float8, model_v float8,
  load_v float8, load_kn float8, stroke_mm float8, strain float8, command_v float8, gain_k1 float8,
  gain_k2 float8, gain_kr float8"
chunks="test_uuid uuid NOT NULL, first_tick bigint NOT NULL, tick bigint[], t_s float8[],
  demand_v float8[], model_v float8[], load_v float8[], load_kn float8[], stroke_mm float8[],
  strain float8[], command_v float8[], gain_k1 float8[], gain_k2 float8[], gain_kr float8[],
  PRIMARY KEY (test_uuid, first_tick)"
compress() { # lz4 | external
  local out="" c
  for c in tick t_s demand_v model_v load_v load_kn stroke_mm strain command_v gain_k1 gain_k2 gain_kr; do
    if [ "$1" = lz4 ]; then out="$out, ALTER $c SET COMPRESSION lz4"; else out="$out, ALTER $c SET STORAGE EXTERNAL"; fi
  done
  echo "ALTER TABLE x ${out#, }"
}
run() { # NAME CREATE PRE FILE
  q -c "DROP TABLE IF EXISTS x" -c "$2"
  for i in 1 2 3; do
    ms=$(q <<SQL | grep -o 'Time: [0-9.]* ms' | awk '{s += $2} END {print s}'
\timing on
BEGIN;
$3
COPY x FROM '$4' BINARY;
COMMIT;
SQL
)
    echo "$1 run $i: $ms ms, load $(cut -d' ' -f1 /proc/loadavg)"
    q -c "UPDATE x SET test_uuid = gen_random_uuid() WHERE test_uuid = '6f1c1d3e-7a4b-4c2d-9e8f-0123456789ab'"
  done
  q -c "DROP TABLE x"
}
run "rows, primary key" "CREATE TABLE x ($rows, PRIMARY KEY (test_uuid, tick))" "" "$dir/rows.bin"
run "rows, heap only" "CREATE TABLE x ($rows)" "" "$dir/rows.bin"
run "rows, primary key, synchronous_commit off" "CREATE TABLE x ($rows, PRIMARY KEY (test_uuid, tick))" \
  "SET LOCAL synchronous_commit = off;" "$dir/rows.bin"
run "chunks of 1024, lz4" "CREATE TABLE x ($chunks); $(compress lz4)" "" "$dir/chunks.bin"
run "chunks of 1024, uncompressed" "CREATE TABLE x ($chunks); $(compress external)" "" "$dir/chunks.bin"
run "chunks of 1024, pglz" "CREATE TABLE x ($chunks)" "" "$dir/chunks.bin"
run "chunks of 1024, lz4, synchronous_commit off" "CREATE TABLE x ($chunks); $(compress lz4)" \
  "SET LOCAL synchronous_commit = off;" "$dir/chunks.bin"
rm -f "$dir/rows.bin" "$dir/chunks.bin"
