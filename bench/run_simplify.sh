#!/usr/bin/env bash
# Builds (Release), installs the benchmark-only peer libmeshoptimizer-dev when
# it is missing, fetches the Stanford dragon ladder when the dragon is asked
# for, runs bench_simplify and writes the section "## Simplification" of
# bench/RESULTS.md (other sections are kept).
#
#   bench/run_simplify.sh                       # bimba armadillo res2
#   bench/run_simplify.sh bimba armadillo       # a subset
#   MSDM_BENCH_CACHE=/tmp/c MSDM_BENCH_BUILD=/tmp/b bench/run_simplify.sh
#   MSDM_BENCH_NO_BUILD=1 bench/run_simplify.sh   # use the binaries already in the build folder
#
# Extra options for bench_simplify go in BENCH_SIMPLIFY_ARGS, e.g.
# BENCH_SIMPLIFY_ARGS="--speed-runs 5 --ratios 0.25,0.1 --ours-timeout 300".
# OpenMesh's floor is also classified on dragon res4 and res3 (a second,
# short run); BENCH_SIMPLIFY_NO_LADDER=1 skips it.
set -euo pipefail

# Sets here (bench/), root, build ($MSDM_BENCH_BUILD or build-bench) and results (bench/RESULTS.md).
# shellcheck source=bench/lib.sh
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
section="## Simplification"
meshes=("$@")
[[ ${#meshes[@]} -gt 0 ]] || meshes=(bimba armadillo res2)
read -r -a extra <<< "${BENCH_SIMPLIFY_ARGS:-}"

# Benchmark-only peer (not in scripts/setup.sh: the library never links it).
if ! dpkg-query -W -f='${Status}' libmeshoptimizer-dev 2>/dev/null | grep -q 'install ok installed'; then
  echo "installing libmeshoptimizer-dev (benchmark peer)" >&2
  sudo=()
  [[ $(id -u) -eq 0 ]] || sudo=(sudo)
  "${sudo[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq libmeshoptimizer-dev >/dev/null
fi

need_dragon=""
[[ -n "${BENCH_SIMPLIFY_NO_LADDER:-}" ]] || need_dragon=1
for m in "${meshes[@]}"; do
  case "$m" in res2 | res3 | res4 | vrip | dragon) need_dragon=1 ;; esac
done
[[ -z "$need_dragon" ]] || "$here/fetch_dragon.sh"

if [[ -z "${MSDM_BENCH_NO_BUILD:-}" ]]; then
  cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DMSDM_BUILD_TESTS=OFF -DMSDM_BUILD_BENCH=ON >/dev/null
  cmake --build "$build" -j"$(nproc)" --target msdm_tool bench_simplify
fi
[[ -x "$build/bench/bench_simplify" ]] || { echo "no $build/bench/bench_simplify" >&2; exit 1; }

bench_machine "$root"
meshopt_version="$(dpkg-query -W -f='${Version}' libmeshoptimizer-dev 2>/dev/null || echo unknown)"
cgal_version="$(dpkg-query -W -f='${Version}' libcgal-dev 2>/dev/null || echo unknown)"
openmesh_version="$(dpkg-query -W -f='${Version}' libopenmesh-dev 2>/dev/null || echo unknown)"

log="$(mktemp)"
body="$(mktemp)"
trap 'rm -f "$log" "$body"' EXIT
status=0
"$build/bench/bench_simplify" "${extra[@]}" "${meshes[@]}" | tee "$log" || status=$?
# OpenMesh's floor alone on the smaller dragon reconstructions (issue 3 says
# they resist OpenMesh below about a third of their vertices).
diag_log=""
diag_cmd=""
if [[ -z "${BENCH_SIMPLIFY_NO_LADDER:-}" ]]; then
  diag_log="$(mktemp)"
  trap 'rm -f "$log" "$body" "$diag_log"' EXIT
  "$build/bench/bench_simplify" --only-diagnose res4 res3 | tee "$diag_log" || status=$?
  diag_cmd="$(sed -n 's/^reproduce: //p' "$diag_log")"
fi
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
cmd="$(sed -n 's/^reproduce: //p' "$log")"

{
  echo "$section"
  echo
  echo "\`msdm simplify\` against peer decimators at equal vertex counts (issue 3). Each input is loaded with"
  echo "\`msdm::load_mesh\` (non-manifold vertices split); every method decimates it to 25%, 10% and 5% of its"
  echo "vertices with faces; the output is written as OFF, loaded back and measured against the input: symmetric"
  echo "MSDM2 (3 scales) and symmetric Hausdorff RMS (relative to the input's bounding-box diagonal, 10 samples"
  echo "per face). Peers (linked by the benchmark only, bench/peers*.cpp): OpenMesh Decimater with ModQuadric +"
  echo "ModNormalFlipping (defaults: no error limit, 90 degrees); meshoptimizer \`meshopt_simplify\` (options 0, no"
  echo "error limit; its index target is rescaled until the referenced vertices are within 0.5% of the target; it"
  echo "keeps vertex positions, so its output is a subset of the input's vertices); CGAL \`edge_collapse\` with"
  echo "\`GarlandHeckbert_plane_policies\` cost and placement, stopped at the vertex count. Peer seconds are the"
  echo "peer's own work in memory (conversion from/to \`msdm::Mesh\` excluded); ours is the JSON \`seconds\` of"
  echo "\`msdm simplify IN OUT --target-vertices N --json\` (whose default takes the geometry cap 0.7) plus each"
  echo "variant's flags (ours-plain \`--geometry-cap 0\`, \`--order quadric\`, \`--symmetric\`, \`--geometry-cap F\`,"
  echo "F from \`--cap\`, 0.7 by default), whose output"
  echo "file is measured the same way (the tool's own \`value\` is its one-direction MSDM2 unless \`--symmetric\`)."
  echo "CPU s: the peer's thread CPU time (the peers are single-threaded); for ours, the whole process's CPU time."
  echo "A \`msdm simplify\` run longer than the timeout (\`--ours-timeout\`) is killed, and the mesh's smaller targets"
  echo "of that order are then not run. The speed test decimates to 10% once more, OpenMesh and ours in turn."
  echo "The last tables decimate with OpenMesh as far as it goes (\`decimate_to(0)\`) and classify every collapse"
  echo "left by the first test that refuses it, in the order of \`BaseDecimaterT::is_collapse_legal\`, with"
  echo "\`TriConnectivity::is_collapse_ok\` split into its parts (re-implemented in bench/peers.cpp and checked"
  echo "against OpenMesh's own answer: last column), then \`ModNormalFlipping\`."
  echo
  echo "- machine: ${cpu:-unknown CPU}, ${cores:-?} cores per socket, $(nproc) CPUs (nproc), $mem memory"
  echo "- date: $started; load average before / after: $load_before / $load_after"
  echo "- source: $commit; peers: OpenMesh $openmesh_version, meshoptimizer $meshopt_version, CGAL $cgal_version (Debian)"
  echo "- command: \`bench/run_simplify.sh ${meshes[*]}\`, which runs"
  echo "  \`${cmd:-"$build/bench/bench_simplify ${extra[*]} ${meshes[*]}"}\`"
  echo
  # Tables (lines starting with "|"), headings, and the lines between them.
  awk '/^### /,0' "$log" | sed -e '/^reproduce: /d' -e '/^problems:/,$d'
  if [[ -n "${diag_log:-}" && -s "$diag_log" ]]; then
    echo
    echo "OpenMesh's floor on the smaller dragon reconstructions (\`${diag_cmd:-}\`):"
    echo
    awk '/^### /,0' "$diag_log" | sed -e '/^reproduce: /d' -e '/^problems:/,$d' -e 's/^### /#### /'
  fi
  echo
  echo "Targets (from the issue): the lowest MSDM2 at every count with Hausdorff RMS within 1.5x of the best;"
  echo "decimating to 10% in at most 1.5x the time of OpenMesh's plain quadric decimation."
  bench_problems "$log" "$status" bench_simplify
} > "$body"

bench_write_section "$results" "$section" "$body"
exit $status
