# jishou::kernels — the OpenCL runtime (devices, programs, the PoCL environment) and the OpenCL C
# kernels (real .cl files, embedded at build time). Imports only library/ (errors, CPU count, cache).
jishou_add_room(kernels)
file(GLOB JISHOU_CL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cl/*.cl)
list(SORT JISHOU_CL_SOURCES)
set(JISHOU_CL_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/cl_sources_embedded.cpp)
add_custom_command(OUTPUT ${JISHOU_CL_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${JISHOU_CL_EMBEDDED} "-DSOURCES=${JISHOU_CL_SOURCES}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_cl.cmake
  DEPENDS ${JISHOU_CL_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_cl.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)
target_sources(jishou_kernels PRIVATE ${JISHOU_CL_EMBEDDED})
target_link_libraries(jishou_kernels PUBLIC jishou::library OpenCL::OpenCL TBB::tbb)
