# jishou::engine — survey clouds and their I/O, Embree sampling, features, registration.
jishou_add_room(engine)
target_link_libraries(jishou_engine PUBLIC jishou::library TBB::tbb PRIVATE embree nanoflann::nanoflann)
