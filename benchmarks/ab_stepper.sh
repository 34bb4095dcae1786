#!/usr/bin/env bash
# A/B timing of the transient stepper (examples/profile_stepper.rs) between two git revisions.
#
#   benchmarks/ab_stepper.sh REV_A REV_B "l_mm steps tol [amp_um]" [RUNS]
#   e.g. benchmarks/ab_stepper.sh 0fc9e27 HEAD "1.0 400 1e-6" 15
#
# Builds profile_stepper at both revisions (shared target dir target/ab, so the second build
# recompiles only railcorr), then runs the two binaries alternately RUNS times (default 11) with
# RC_REPS=1 and prints, per revision, the min and the median over the runs of each run's median
# step time, and the tangential passes per step (exact). Why alternately and min/median: on the
# shared VMs the speed drifts by up to 2x within minutes, so only interleaved runs compare.
set -euo pipefail
[ $# -ge 3 ] || { sed -n '2,10p' "$0"; exit 2; }
rev_a=$1 rev_b=$2 args=$3 runs=${4:-11}
root=$(git rev-parse --show-toplevel)
tmp=$(mktemp -d)
trap 'git -C "$root" worktree prune; rm -rf "$tmp"' EXIT
for tag in a b; do
    rev=$rev_a; [ "$tag" = b ] && rev=$rev_b
    git -C "$root" worktree add -q --detach "$tmp/wt_$tag" "$rev"
    (cd "$tmp/wt_$tag" && CARGO_TARGET_DIR="$root/target/ab" \
        cargo build --quiet --release --locked --example profile_stepper)
    cp "$root/target/ab/release/examples/profile_stepper" "$tmp/bin_$tag"
    git -C "$root" worktree remove --force "$tmp/wt_$tag"
done
for _ in $(seq "$runs"); do
    for tag in a b; do
        # shellcheck disable=SC2086  # args is a list of words
        echo "$tag $(RC_REPS=1 "$tmp/bin_$tag" $args | awk '{print $4, $12}')"
    done
done | python3 -c '
import statistics, sys
t, p = {"a": [], "b": []}, {}
for line in sys.stdin:
    tag, ms, passes = line.split()
    t[tag].append(float(ms))
    p[tag] = passes
for tag, rev in (("a", sys.argv[1]), ("b", sys.argv[2])):
    print(f"{rev:>12}: step min {min(t[tag]):.4f} ms, median {statistics.median(t[tag]):.4f} ms"
          f" over {len(t[tag])} runs; tangential passes/step {p[tag]}")
' "$rev_a" "$rev_b"
