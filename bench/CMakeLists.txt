# One benchmark executable: the project's warnings, the library, OpenMP, the
# default cache folder (bench/cache) every benchmark reads, and the tool's
# allocation functions (examples/msdm/allocation.cpp), so that what a
# benchmark times in-process allocates as the tool does.
function(msdm_add_bench name)
  add_executable(${name} ${ARGN} ${PROJECT_SOURCE_DIR}/examples/msdm/allocation.cpp)
  target_compile_options(${name} PRIVATE ${MSDM_WARNINGS})
  target_link_libraries(${name} PRIVATE msdm::msdm OpenMP::OpenMP_CXX)
  target_compile_definitions(${name} PRIVATE MSDM_BENCH_DEFAULT_CACHE="${CMAKE_CURRENT_SOURCE_DIR}/cache")
endfunction()

# What the benchmarks share (bench/bench_util.h): arguments, spawning and
# measuring a process, its JSON, timing, the closing lines.
add_library(bench_util STATIC bench_util.cpp)
target_compile_options(bench_util PRIVATE ${MSDM_WARNINGS})
target_include_directories(bench_util PUBLIC ${PROJECT_SOURCE_DIR})

# Benchmarks. bench_compare times MSDM and MSDM2 on the Stanford dragon
# ladder (fetched by bench/fetch_dragon.sh, run by bench/run_compare.sh) and
# measures the peak memory of a `msdm compare` process run.
msdm_add_bench(bench_compare bench_compare.cpp)
target_link_libraries(bench_compare PRIVATE bench_util)
target_compile_definitions(bench_compare PRIVATE MSDM_BENCH_TOOL="$<TARGET_FILE:msdm_tool>")
# The peak-memory measurement runs the tool: build it with the benchmark.
add_dependencies(bench_compare msdm_tool)

# bench_simplify compares `msdm simplify` with peer decimators (issue 3):
# OpenMesh's Decimater, meshoptimizer (Debian libmeshoptimizer-dev) and CGAL's
# Garland-Heckbert edge collapse. The peers are linked by this benchmark only
# (bench/peers*.cpp), never by the library. Run by bench/run_simplify.sh,
# which installs libmeshoptimizer-dev when it is missing.
find_package(meshoptimizer CONFIG QUIET)
if(meshoptimizer_FOUND)
  # CGAL's edge collapse, in its own object library: its headers and
  # -frounding-math stay out of the other benchmark files.
  add_library(bench_peers_cgal OBJECT peers_cgal.cpp)
  target_compile_options(bench_peers_cgal PRIVATE ${MSDM_WARNINGS})
  target_include_directories(bench_peers_cgal PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(bench_peers_cgal PRIVATE CGAL::CGAL OpenMeshCore Eigen3::Eigen)
  msdm_add_bench(bench_simplify bench_simplify.cpp peers.cpp $<TARGET_OBJECTS:bench_peers_cgal>)
  target_include_directories(bench_simplify PRIVATE ${PROJECT_SOURCE_DIR})
  # Not CGAL::CGAL itself: its -frounding-math would reach the OpenMesh and
  # meshoptimizer adapters and the timings; only its GMP/MPFR libraries.
  target_link_libraries(bench_simplify PRIVATE bench_util OpenMeshTools meshoptimizer::meshoptimizer
                        ${GMPXX_LIBRARIES} ${MPFR_LIBRARIES} ${GMP_LIBRARIES} nlohmann_json::nlohmann_json)
  target_compile_definitions(bench_simplify PRIVATE
    MSDM_BENCH_TOOL="$<TARGET_FILE:msdm_tool>"
    MSDM_BENCH_DEFAULT_DATA="${PROJECT_SOURCE_DIR}/../shared/data/mepp2")
  add_dependencies(bench_simplify msdm_tool)
else()
  message(STATUS "meshoptimizer not found (Debian libmeshoptimizer-dev): bench_simplify not built; "
                 "bench/run_simplify.sh installs it")
endif()

# bench_quantize: the bits `msdm quantize` chooses and the watermark strength
# `msdm watermark embed` reaches at MSDM budgets, with the attack table
# (bench/run_quantize.sh writes its section of bench/RESULTS.md).
msdm_add_bench(bench_quantize bench_quantize.cpp)
target_link_libraries(bench_quantize PRIVATE bench_util)
target_compile_definitions(bench_quantize PRIVATE MSDM_BENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

# bench_adaptive_quantize: uniform bits against octree cells with their own
# bit depths (control/adaptive_bit_search.h) at the same budgets.
msdm_add_bench(bench_adaptive_quantize bench_adaptive_quantize.cpp)
target_link_libraries(bench_adaptive_quantize PRIVATE bench_util)
target_compile_definitions(bench_adaptive_quantize PRIVATE MSDM_BENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

# Incremental engine: update after one collapse versus a full evaluation.
msdm_add_bench(bench_engine bench_engine.cpp)

# bench_degenerate: `msdm compare` on degenerate copies of a mesh (vertices
# collapsed onto one point, flattened, squashed onto a line, quantized to 2
# bits): the times and values of the cases a sound mesh never reaches.
msdm_add_bench(bench_degenerate bench_degenerate.cpp)
target_link_libraries(bench_degenerate PRIVATE bench_util)
target_compile_definitions(bench_degenerate PRIVATE
  MSDM_BENCH_TOOL="$<TARGET_FILE:msdm_tool>"
  MSDM_BENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
add_dependencies(bench_degenerate msdm_tool)
