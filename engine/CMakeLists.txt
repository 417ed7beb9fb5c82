# jishou::engine — survey clouds and their I/O, Embree sampling, features, registration, and the
# compute backends of its data-parallel stages (CPU, and OpenCL through kernels/).
jishou_add_room(engine)
target_link_libraries(jishou_engine PUBLIC jishou::library jishou::kernels TBB::tbb PRIVATE embree nanoflann::nanoflann)
