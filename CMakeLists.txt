cmake_minimum_required(VERSION 3.21)
project(hype
  VERSION 0.1.0
  DESCRIPTION "Header-only C++20 toolkit for hybrid motion planning with ego proposal-conditioned predictions"
  LANGUAGES CXX)

include(GNUInstallDirs)

option(HYPE_BUILD_TESTS "Build hype's tests" ${PROJECT_IS_TOP_LEVEL})
option(HYPE_BUILD_EXAMPLES "Build hype's examples" ${PROJECT_IS_TOP_LEVEL})
option(HYPE_BUILD_BENCHMARKS "Build hype's benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(HYPE_BUILD_TOOLS "Build hype's command-line tools (evaluation)" ${PROJECT_IS_TOP_LEVEL})
option(HYPE_INSTALL "Generate hype's install rules" ${PROJECT_IS_TOP_LEVEL})
option(HYPE_WITH_IO "Provide the optional component hype::io (scene file readers; needs pugixml)" ON)
option(HYPE_WERROR "Treat warnings as errors in hype's own targets" OFF)
option(HYPE_HEADER_CHECK "Compile every public header on its own (target hype_header_check; CI does it with Clang)" OFF)
option(HYPE_NATIVE "Compile hype's benchmarks for this machine's CPU (-march=native), e.g. to compare with PyTorch" OFF)
set(HYPE_SANITIZE "" CACHE STRING "Sanitizers for hype's own targets, e.g. address,undefined")
option(HYPE_FUZZ "Build the libFuzzer targets of tests/fuzz (needs Clang; docs/testing.md)" OFF)
option(HYPE_PYTHON "Build the Python module hype when pybind11 and Python are found (docs/python.md)" ${PROJECT_IS_TOP_LEVEL})

# Eigen 3.4 only when the parent project has not provided it.
if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
endif()

add_library(hype INTERFACE)
add_library(hype::hype ALIAS hype)
target_include_directories(hype INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(hype INTERFACE cxx_std_20)
target_link_libraries(hype INTERFACE Eigen3::Eigen)

# Optional component hype::io: readers of scene files (CommonRoad XML), with pugixml as its own dependency.
if(HYPE_WITH_IO)
  if(NOT TARGET pugixml::pugixml)
    find_package(pugixml CONFIG)
  endif()
  if(TARGET pugixml::pugixml)
    add_library(hype_io INTERFACE)
    add_library(hype::io ALIAS hype_io)
    set_target_properties(hype_io PROPERTIES EXPORT_NAME io)
    target_link_libraries(hype_io INTERFACE hype pugixml::pugixml)
  else()
    message(STATUS "hype: pugixml not found, the optional component hype::io is not available")
  endif()
endif()

include(cmake/hype_targets.cmake)

# The tools' and the demo's private libraries: CLI11 (arguments), nlohmann/json and fmt (Debian:
# libcli11-dev nlohmann-json3-dev libfmt-dev). The library's headers need none of them.
if(HYPE_BUILD_TOOLS OR HYPE_BUILD_EXAMPLES)
  find_package(CLI11 CONFIG)
  find_package(nlohmann_json 3 CONFIG)
  find_package(fmt CONFIG)
  if(NOT TARGET CLI11::CLI11 OR NOT TARGET nlohmann_json::nlohmann_json OR NOT TARGET fmt::fmt)
    message(FATAL_ERROR "hype: the tools and the demo need CLI11, nlohmann/json and fmt "
                        "(apt-get install libcli11-dev nlohmann-json3-dev libfmt-dev), or configure with "
                        "-DHYPE_BUILD_TOOLS=OFF -DHYPE_BUILD_EXAMPLES=OFF")
  endif()
  add_library(hype_tool_libs INTERFACE)
  target_link_libraries(hype_tool_libs INTERFACE CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
  target_include_directories(hype_tool_libs INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tools)
endif()

if(HYPE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HYPE_BUILD_EXAMPLES)
  if(NOT HYPE_BUILD_TESTS)
    enable_testing()
  endif()
  add_subdirectory(examples)
endif()
if(HYPE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(HYPE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(HYPE_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(HYPE_PYTHON)
  add_subdirectory(python)
endif()

if(HYPE_INSTALL)
  include(CMakePackageConfigHelpers)
  set(HYPE_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/hype)
  install(TARGETS hype EXPORT hypeTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT hypeTargets NAMESPACE hype:: DESTINATION ${HYPE_CMAKE_DIR})
  if(TARGET hype_io)
    install(TARGETS hype_io EXPORT hypeIoTargets)
    install(EXPORT hypeIoTargets NAMESPACE hype:: DESTINATION ${HYPE_CMAKE_DIR})
  endif()
  # The trained weights and their model cards (not the parity fixture, which only the tests read):
  # <prefix>/share/hype/models/ngsim-realtime, found through hypeConfig.cmake's HYPE_MODELS_DIR.
  set(HYPE_MODELS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/hype/models)
  install(DIRECTORY models/ DESTINATION ${HYPE_MODELS_INSTALL_DIR} PATTERN "parity.safetensors" EXCLUDE)
  configure_package_config_file(cmake/hypeConfig.cmake.in ${PROJECT_BINARY_DIR}/hypeConfig.cmake
    INSTALL_DESTINATION ${HYPE_CMAKE_DIR} PATH_VARS HYPE_MODELS_INSTALL_DIR)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/hypeConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${PROJECT_BINARY_DIR}/hypeConfig.cmake ${PROJECT_BINARY_DIR}/hypeConfigVersion.cmake
    DESTINATION ${HYPE_CMAKE_DIR})
  install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
endif()
