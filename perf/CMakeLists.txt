# Google Benchmark and end-to-end benchmarks; each *_bench.cpp is one executable.
find_package(benchmark REQUIRED)
file(GLOB JISHOU_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${JISHOU_BENCHES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE jishou::synth jishou::scheduler jishou::roof jishou::kernels jishou::engine
    jishou::library jishou_fixtures benchmark::benchmark TBB::tbb)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/perf)
  target_compile_definitions(${name} PRIVATE JISHOU_SHARED_DIR_DEFAULT="${PROJECT_SOURCE_DIR}/../shared")
  jishou_warnings(${name})
endforeach()
# The detector benchmark runs the YOLO network (OpenCV dnn) on generated images.
if(TARGET detector_bench)
  target_link_libraries(detector_bench PRIVATE jishou::detection jishou::opencv_io)
endif()
# The start-up benchmark spawns the CLI and loads the imaging module on its own, for the baseline.
if(TARGET startup_bench)
  target_compile_definitions(startup_bench PRIVATE JISHOU_CLI="$<TARGET_FILE:jishou>"
    JISHOU_IMAGING_MODULE_PATH="$<TARGET_FILE:jishou_imaging>")
  target_link_libraries(startup_bench PRIVATE ${CMAKE_DL_LIBS})
  add_dependencies(startup_bench jishou jishou_imaging)
endif()
# roof_bench measures OpenCV contrib's point-pair-feature detector (ppf_match_3d) beside the roof stage.
if(TARGET roof_bench)
  find_library(JISHOU_OPENCV_surface_matching opencv_surface_matching REQUIRED)
  target_sources(roof_bench PRIVATE ppf_peer.cpp)
  target_link_libraries(roof_bench PRIVATE jishou::opencv ${JISHOU_OPENCV_surface_matching})
endif()
