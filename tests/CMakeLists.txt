# One GoogleTest executable per *_test.cpp file, each test registered with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)
# test_support.cpp once for all test executables (run_cli needs the CLI's path, shared_dir ../shared).
add_library(jishou_test_support STATIC test_support.cpp)
target_link_libraries(jishou_test_support PUBLIC jishou_fixtures jishou::synth GTest::gtest)
target_compile_definitions(jishou_test_support PRIVATE
  JISHOU_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
  JISHOU_CLI="$<TARGET_FILE:jishou>")
jishou_warnings(jishou_test_support)
file(GLOB JISHOU_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${JISHOU_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE jishou_test_support jishou::synth jishou::scheduler jishou::detection jishou::kernels jishou::engine
    jishou::library GTest::gtest GTest::gtest_main TBB::tbb)
  add_dependencies(${name} jishou)
  jishou_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
# The buildings test reads roof.glb back with tinygltf and preview.png with OpenImageIO.
if(TARGET buildings_test)
  find_package(TinyGLTF REQUIRED)
  find_package(OpenImageIO REQUIRED)
  target_link_libraries(buildings_test PRIVATE TinyGLTF::TinyGLTF OpenImageIO::OpenImageIO)
endif()
# The cameras test writes a JPEG with an EXIF orientation tag (OpenImageIO).
if(TARGET cameras_test)
  target_link_libraries(cameras_test PRIVATE OpenImageIO::OpenImageIO)
endif()
# The detector test crafts images and reads them back with OpenCV.
if(TARGET detector_test)
  target_link_libraries(detector_test PRIVATE jishou::opencv_io)
endif()
# The house's layering (README layout table): the tree passes, and an injected violation fails.
add_test(NAME layering COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_layering.sh ${PROJECT_SOURCE_DIR})
add_test(NAME layering_catches_a_violation
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layering_violation_test.sh ${PROJECT_SOURCE_DIR})
# One definition rule: no two files define a namespace-scope type of one qualified name.
# No function of engine/, scheduler/, roof/ over 120 lines (issue 13); an injected one fails.
add_test(NAME function_length COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_function_length.sh ${PROJECT_SOURCE_DIR})
add_test(NAME function_length_catches_a_long_one
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/function_length_violation_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME type_names COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_type_names.sh ${PROJECT_SOURCE_DIR})
add_test(NAME type_names_catch_a_clash
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/type_names_violation_test.sh ${PROJECT_SOURCE_DIR})
# The statuses test edits a ledger with SQLite directly.
if(TARGET statuses_test)
  find_package(SQLite3 REQUIRED)
  target_link_libraries(statuses_test PRIVATE SQLite::SQLite3)
endif()
