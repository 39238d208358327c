#!/usr/bin/env bash
# Builds (Release), fetches the Stanford dragon ladder, runs bench_quantize on
# bimba, armadillo (../shared/data/mepp2) and the dragon res2 (112k) and
# writes the section "quantize and watermark: bits and strength at MSDM
# budgets" of bench/RESULTS.md (other sections are kept).
#
#   bench/run_quantize.sh                        # bimba armadillo dragon-res2
#   bench/run_quantize.sh bimba dragon-res4      # a subset
#   MSDM_BENCH_CACHE=/tmp/c MSDM_BENCH_BUILD=/tmp/b bench/run_quantize.sh
#
# Extra options for bench_quantize go in BENCH_QUANTIZE_ARGS, e.g.
# BENCH_QUANTIZE_ARGS="--payload-bits 32 --threads 1".
set -euo pipefail

# Sets here (bench/), root, build ($MSDM_BENCH_BUILD or build-bench) and results (bench/RESULTS.md).
# shellcheck source=bench/lib.sh
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
cache="${MSDM_BENCH_CACHE:-$here/cache}"
section="## quantize and watermark: bits and strength at MSDM budgets"
meshes=("$@")
[[ ${#meshes[@]} -gt 0 ]] || meshes=(bimba armadillo dragon-res2)
read -r -a extra <<< "${BENCH_QUANTIZE_ARGS:-}"

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DMSDM_BUILD_TESTS=OFF -DMSDM_BUILD_BENCH=ON >/dev/null
cmake --build "$build" -j"$(nproc)" --target bench_quantize
MSDM_BENCH_CACHE="$cache" "$here/fetch_dragon.sh" >/dev/null

bench_machine "$root"

log="$(mktemp)"
body="$(mktemp)"
trap 'rm -f "$log" "$body"' EXIT
status=0
t0=$(date +%s)
"$build/bench/bench_quantize" --cache "$cache" "${extra[@]}" "${meshes[@]}" | tee "$log" || status=$?
elapsed=$(( $(date +%s) - t0 ))
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
cmd="$(sed -n 's/^reproduce: //p' "$log")"

{
  echo "$section"
  echo
  echo "\`search_bits\` (what \`msdm quantize --max-msdm X\` runs) and \`search_strength\` (\`msdm watermark embed"
  echo "--max-msdm X\`) at MSDM budgets 0.1, 0.2 and 0.3, MSDM with the seed's parameters against the input mesh."
  echo "Quantization: Draco's convention (grid on the largest bbox side, 2^q - 1 steps); the search starts at 4 bits"
  echo "and goes up to the first depth within budget, then evaluates two more; \"q-1\" is the score one bit below"
  echo "the answer (over the budget by construction). Draco's default is 11 bits, gltfpack's 14."
  echo "Watermark: Cho-Prost-Jung method I, 64-bit payload (fixed, from splitmix64 seed 2007), key \`msdm-bench\`;"
  echo "alpha bisected on [0.005, 0.45] to 0.001; \"none\" when even alpha = 0.005 exceeds the budget (method I moves"
  echo "every bin whose natural mean is on the wrong side of 1/2, whatever alpha). BER tables: the mark of each budget"
  echo "under the attacks of \`msdm watermark attack\` (noise per coordinate in units of maxdim; Taubin lambda 0.5,"
  echo "mu -0.53; simplification = \`msdm::simplify\` in quadric order (no budget) to the fraction of the vertices;"
  echo "similarity: random"
  echo "rotation, scale, translation, seed 1), with the MSDM of the attacked mesh against the marked one in"
  echo "parentheses (projection mode, \`msdm_projected\`, after simplification; the reordered mesh is scored with its"
  echo "order restored)."
  echo
  echo "- machine: $(nproc) CPUs (nproc), ${cpu:-unknown CPU}, $mem memory (shared with other jobs)"
  echo "- date: $started; load average before / after: $load_before / $load_after; wall time ${elapsed} s"
  echo "- source: $commit"
  echo "- command: \`bench/run_quantize.sh ${meshes[*]}\`, which runs"
  echo "  \`${cmd:-"$build/bench/bench_quantize ${extra[*]} ${meshes[*]}"}\`"
  sed -n '/^$/,$p' "$log" | sed '/^problems:/,$d' | sed '/^reproduce: /d'
  bench_problems "$log" "$status" bench_quantize
} > "$body"

bench_write_section "$results" "$section" "$body"
exit $status
