#!/usr/bin/env bash
# The longer fuzzing run: the readers of outside input (tests/native/fuzz.rs)
# on many more mutated inputs than CI gives them, under several seeds.
#
#   FUZZ_EXECS=200000 SEEDS="1 2 3" scripts/fuzz.sh
#
# Prints, per seed and reader, the executions, the corpus it grew, the
# distinct outcomes, the slowest input, crashes and hangs; a crash or hang
# leaves its input in target/fuzz-failures/ and fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
export FUZZ_EXECS="${FUZZ_EXECS:-200000}"
for seed in ${SEEDS:-1 2 3}; do
  echo "== seed $seed, $FUZZ_EXECS executions per reader"
  FUZZ_SEED="$seed" cargo test --test native fuzz::no_reader_panics -- --nocapture 2>&1 |
    grep -E '^fuzz |test result|panicked|crash on|hang on'
done
