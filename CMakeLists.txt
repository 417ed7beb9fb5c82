cmake_minimum_required(VERSION 3.25)
project(jishou VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the engine is numeric code and debug builds are 20x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(JISHOU_BUILD_TESTS "Build the GoogleTest suite" ON)
option(JISHOU_BUILD_PERF "Build the benchmarks under perf/" ON)
option(JISHOU_WERROR "Treat warnings as errors" OFF)
option(JISHOU_FUZZ "Build only the libFuzzer targets (needs clang)" OFF)
# Sanitizers for every target (scripts/test.sh builds the CTest suite with address,undefined);
# every finding stops the program (no recovery), so a test that meets one fails.
set(JISHOU_SANITIZE "" CACHE STRING "Sanitizers for every target: address,undefined or thread (empty: none)")
if(JISHOU_SANITIZE AND NOT JISHOU_FUZZ)
  add_compile_options(-fsanitize=${JISHOU_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 warns falsely of maybe-uninitialized std::function members (std::regex) under the sanitizers.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  add_link_options(-fsanitize=${JISHOU_SANITIZE})
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Per-target warnings: every jishou target calls this (GCC's -Wshadow=local is clang's
# -Wshadow-uncaptured-local: a local that hides another local).
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set(JISHOU_SHADOW_WARNING -Wshadow-uncaptured-local)
else()
  set(JISHOU_SHADOW_WARNING -Wshadow=local)
endif()
function(jishou_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic ${JISHOU_SHADOW_WARNING}
    -Wno-unknown-pragmas $<$<BOOL:${JISHOU_WERROR}>:-Werror>)
endfunction()

# One static library per room (folder); an INTERFACE target while a room has no sources yet.
# Each room's include root (build/rooms/<room>/, holding only a link to the room's folder) is
# public: a target sees "room/…" headers of its own room and of the rooms it links, nothing else,
# so an include of a room outside the link closure fails to compile (scripts/check_layering.sh
# checks the README's exact table).
function(jishou_add_room name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(sources)
    add_library(jishou_${name} STATIC ${sources})
    jishou_warnings(jishou_${name})
    set(scope PUBLIC)
  else()
    add_library(jishou_${name} INTERFACE)
    set(scope INTERFACE)
  endif()
  set(root ${PROJECT_BINARY_DIR}/rooms/${name})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${root}/${name} SYMBOLIC)
  target_include_directories(jishou_${name} ${scope} ${root})
  add_library(jishou::${name} ALIAS jishou_${name})
  set(JISHOU_ROOM_SCOPE ${scope} PARENT_SCOPE)
endfunction()

if(JISHOU_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(OpenCL REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/JishouOpenCV.cmake)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

add_subdirectory(library)
add_subdirectory(kernels)
add_subdirectory(engine)
add_subdirectory(detection)
add_subdirectory(roof)
add_subdirectory(scheduler)
add_subdirectory(synth)
add_subdirectory(tools)

# Meshes and helpers shared by the tests and the benchmarks (tests/fixtures.hpp).
if(JISHOU_BUILD_TESTS OR JISHOU_BUILD_PERF)
  add_library(jishou_fixtures STATIC tests/fixtures.cpp)
  target_link_libraries(jishou_fixtures PUBLIC jishou::library)
  target_include_directories(jishou_fixtures PUBLIC ${PROJECT_SOURCE_DIR})  # tests/ and perf/ may include every room
  jishou_warnings(jishou_fixtures)
endif()
if(JISHOU_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(JISHOU_BUILD_PERF)
  add_subdirectory(perf)
endif()
