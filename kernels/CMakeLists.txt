# jishou::kernels — OpenCL C kernels (real .cl files, embedded at build time) and their host side.
jishou_add_room(kernels)
target_link_libraries(jishou_kernels ${JISHOU_ROOM_SCOPE} jishou::engine)
