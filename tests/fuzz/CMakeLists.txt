# libFuzzer targets (configure the root with -DJISHOU_FUZZ=ON and CXX=clang++): one executable per
# fuzz_*.cpp, all linked against the file readers compiled here with ASan, UBSan and fuzzer coverage.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "JISHOU_FUZZ needs clang++ (libFuzzer); got ${CMAKE_CXX_COMPILER_ID}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(tinyobjloader QUIET)
find_package(TinyGLTF QUIET)

set(root ${PROJECT_SOURCE_DIR})
# The reader and parser sources (file readers, component codes, catalogue.json, Darknet cfgs), by glob.
file(GLOB reader_sources CONFIGURE_DEPENDS
  ${root}/library/ply.cpp ${root}/library/mesh_io*.cpp ${root}/library/mesh.cpp
  ${root}/library/atomic_file.cpp ${root}/library/error.cpp ${root}/library/fault_injection.cpp ${root}/library/log.cpp ${root}/library/random.cpp
  ${root}/library/codes.cpp ${root}/library/code_tables.cpp ${root}/library/catalogue*.cpp
  ${root}/library/sha256.cpp ${root}/library/text_scan.cpp
  ${root}/engine/cloud.cpp ${root}/engine/cloud_io*.cpp
  ${root}/detection/darknet_cfg.cpp)

set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
add_library(jishou_fuzz_readers STATIC ${reader_sources})
target_include_directories(jishou_fuzz_readers PUBLIC ${root})
target_compile_options(jishou_fuzz_readers PUBLIC ${sanitizers} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(jishou_fuzz_readers PUBLIC -fsanitize=address,undefined)
target_link_libraries(jishou_fuzz_readers PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json)
# The mesh readers use tinyobjloader's double build (as library/CMakeLists.txt) and tinygltf.
if(TARGET tinyobjloader::tinyobjloader_double)
  target_link_libraries(jishou_fuzz_readers PUBLIC tinyobjloader::tinyobjloader_double)
endif()
if(TARGET TinyGLTF::TinyGLTF)
  target_link_libraries(jishou_fuzz_readers PUBLIC TinyGLTF::TinyGLTF)
endif()
# The catalogue hashes mesh files (SHA-256, OpenSSL).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(jishou_fuzz_readers PUBLIC OpenSSL::Crypto)

file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE jishou_fuzz_readers)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()

# Seed corpus writer (a normal program, not a fuzzer): scripts/fuzz.sh runs it into the build folder.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp)
  add_executable(jishou_fuzz_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp)
  target_link_libraries(jishou_fuzz_seeds PRIVATE jishou_fuzz_readers)
  set_target_properties(jishou_fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endif()
