#!/usr/bin/env bash
# Run a domain-gap study row by row and commit each finished row, so that a machine that is lost
# (a preemptible cloud machine) costs at most the row it was running: what is committed survives.
#
# Usage: scripts/study_rows.sh CONFIG STUDY_FOLDER RESULTS_FOLDER [ABLATE OPTIONS...]
#   e.g. scripts/study_rows.sh domain_gap_cpu ~/synthglass-study/domain_gap_cpu docs/study/cpu
#
# For each row of `synthglass ablate --config CONFIG --list-rows` whose row file is not committed
# in RESULTS_FOLDER/rows/ yet: run it into STUDY_FOLDER (which may be empty: a new machine renders
# the data and runs the pretrainings the row needs), copy its row files to RESULTS_FOLDER/rows/,
# rebuild results.csv, results_by_group.csv, results.md and the plots in RESULTS_FOLDER from the
# committed row files (--report-only --rows-from), and commit them: "study: row NAME". A row with a
# failed cell is left uncommitted (its cells are retried when the script runs again) and the
# script goes on with the next row, then exits with status 1. Rerun the same command to go on.
# RESULTS_FOLDER must lie in the git clone the script runs in; only its files are committed.
# ABLATE OPTIONS (e.g. --device cuda, --set key=value) go to every `synthglass ablate` call.
# SYNTHGLASS (default: synthglass) is the command that runs synthglass.
set -euo pipefail

if [ "$#" -lt 3 ]; then
    echo "usage: $0 CONFIG STUDY_FOLDER RESULTS_FOLDER [ABLATE OPTIONS...]" >&2
    exit 2
fi
config=$1 study=$2 results=$3
shift 3
read -r -a synthglass <<< "${SYNTHGLASS:-synthglass}"
ablate=("${synthglass[@]}" ablate --config "$config")

git rev-parse --is-inside-work-tree > /dev/null
mkdir -p "$study" "$results/rows"
listing=$("${ablate[@]}" "$@" --list-rows)  # a config error stops here
mapfile -t rows < <(cut -f1 <<< "$listing")
failed=()
for row in "${rows[@]}"; do
    row_file="$results/rows/$row.csv"
    if git ls-files --error-unmatch -- "$row_file" > /dev/null 2>&1; then
        continue  # committed by an earlier call
    fi
    echo "== row $row"
    status=0
    "${ablate[@]}" "$@" --out "$study" --row "$row" || status=$?
    if [ "$status" -eq 1 ]; then
        echo "== row $row: a cell failed (see $study/results.md); not committed" >&2
        failed+=("$row")
        continue
    elif [ "$status" -ne 0 ]; then
        exit "$status"
    fi
    mkdir -p "$(dirname "$row_file")"
    cp "$study/rows/$row.csv" "$study/rows/$row.by_group.csv" "$(dirname "$row_file")/"
    "${ablate[@]}" "$@" --out "$results" --report-only --rows-from "$results/rows"
    paths=("$row_file" "$results/rows/$row.by_group.csv")
    for output in results.csv results_by_group.csv results.md plot_real_fraction.png \
                  plot_synthetic_size.png plot_knobs.png; do
        if [ -f "$results/$output" ]; then
            paths+=("$results/$output")
        fi
    done
    git add -- "${paths[@]}"
    git commit -q -m "study: row $row" -- "${paths[@]}"
    echo "== row $row: committed"
done
if [ "${#failed[@]}" -gt 0 ]; then
    echo "rows with failed cells (rerun to retry them): ${failed[*]}" >&2
    exit 1
fi
echo "every row of $config is committed in $results/rows"
