cmake_minimum_required(VERSION 3.20)
project(msdm VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MSDM_BUILD_TESTS "Build the test suite" ON)
option(MSDM_BUILD_BENCH "Build the benchmarks" ON)
option(MSDM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(MSDM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(OpenMesh REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
# Ceres: the least-squares fits of calibration/ (psychometric curve, MSDM weights).
find_package(Ceres REQUIRED)
# nlohmann-json (header-only): calibration files inside the library, JSON output of the tool.
find_package(nlohmann_json 3 REQUIRED)

# -Wno-maybe-uninitialized: GCC 12 flags OpenMesh's PropertyT<Vec3d>::push_back
# (it appends a deliberately uninitialised VectorT) inside the standard
# headers, in every file that adds a vertex to a mesh: a false positive.
set(MSDM_WARNINGS -Wall -Wextra -Wno-maybe-uninitialized)

# ---------------------------------------------------------------- library
file(GLOB MSDM_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/metric/*.cpp
  ${PROJECT_SOURCE_DIR}/algorithms/*.cpp
  ${PROJECT_SOURCE_DIR}/control/*.cpp
  ${PROJECT_SOURCE_DIR}/calibration/*.cpp)
# CGAL (double-precision polygon-soup IO) is confined to the one file that
# reads meshes: its -frounding-math and headers stay out of the metric code.
list(REMOVE_ITEM MSDM_SOURCES ${PROJECT_SOURCE_DIR}/metric/mesh_io.cpp)
add_library(msdm_cgal_io OBJECT metric/mesh_io.cpp)
target_compile_options(msdm_cgal_io PRIVATE ${MSDM_WARNINGS})
target_include_directories(msdm_cgal_io PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(msdm_cgal_io PRIVATE CGAL::CGAL OpenMeshCore Eigen3::Eigen)
get_target_property(_cgal_inc CGAL::CGAL INTERFACE_INCLUDE_DIRECTORIES)
if(_cgal_inc)
  target_include_directories(msdm_cgal_io SYSTEM PRIVATE ${_cgal_inc})
endif()

add_library(msdm STATIC ${MSDM_SOURCES} $<TARGET_OBJECTS:msdm_cgal_io>)
add_library(msdm::msdm ALIAS msdm)
target_compile_options(msdm PRIVATE ${MSDM_WARNINGS})
target_compile_definitions(msdm PUBLIC _USE_MATH_DEFINES)
target_include_directories(msdm PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/msdm>)
# OpenMesh and Eigen appear in the public headers; OpenMP stays inside the
# library.
target_link_libraries(msdm
  PUBLIC OpenMeshCore OpenMeshTools Eigen3::Eigen
  PRIVATE OpenMP::OpenMP_CXX)
target_link_libraries(msdm PRIVATE Ceres::ceres $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

# ---------------------------------------------------------------- tool
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB MSDM_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/msdm/*.cpp)
add_executable(msdm_tool ${MSDM_TOOL_SOURCES})
set_target_properties(msdm_tool PROPERTIES OUTPUT_NAME msdm)
target_compile_options(msdm_tool PRIVATE ${MSDM_WARNINGS})
target_link_libraries(msdm_tool PRIVATE msdm::msdm CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt OpenMP::OpenMP_CXX)

# The demo's mesh generator (scripts/demo.sh).
add_executable(msdm_make_demo examples/make_demo.cpp)
target_compile_options(msdm_make_demo PRIVATE ${MSDM_WARNINGS})
target_link_libraries(msdm_make_demo PRIVATE msdm::msdm)

# ---------------------------------------------------------------- install
install(TARGETS msdm EXPORT msdmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS msdm_tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(dir metric algorithms control calibration)
  install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/msdm/${dir}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(EXPORT msdmTargets NAMESPACE msdm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/msdm)
configure_package_config_file(cmake/msdmConfig.cmake.in
  ${PROJECT_BINARY_DIR}/msdmConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/msdm)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/msdmConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/msdmConfig.cmake ${PROJECT_BINARY_DIR}/msdmConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/msdm)

# ---------------------------------------------------------------- tests, bench
if(MSDM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MSDM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
