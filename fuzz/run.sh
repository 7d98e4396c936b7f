#!/bin/sh
# Fuzzes one target for SECONDS (default 600) with the limits of README.md, starting from
# the committed seeds; new inputs go to corpus/TARGET, crashes to artifacts/TARGET.
# Usage (from fuzz/): ./run.sh TARGET [SECONDS]   (NO_BUILD=1: use the last build)
set -eu
target=$1
seconds=${2:-600}
[ "${NO_BUILD:-0}" = 1 ] || cargo +nightly fuzz build -s none "$target"
mkdir -p "corpus/$target" "artifacts/$target"
exec "target/x86_64-unknown-linux-gnu/release/$target" "corpus/$target" "seeds/$target" \
    -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
    -artifact_prefix="artifacts/$target/" -print_final_stats=1
