# One GoogleTest executable per *_test.cpp file, each test registered with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB JISHOU_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${JISHOU_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} test_support.cpp)
  target_link_libraries(${name} PRIVATE jishou::scheduler jishou::kernels jishou::engine
    jishou::library GTest::gtest GTest::gtest_main TBB::tbb)
  target_compile_definitions(${name} PRIVATE
    JISHOU_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    JISHOU_CLI="$<TARGET_FILE:jishou>")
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
