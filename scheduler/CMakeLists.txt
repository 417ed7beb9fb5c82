# jishou::scheduler — building inputs, the oneTBB flow-graph run, the run
# ledger (SQLite) and the per-building outputs (placements.json, roof.glb, preview.png).
find_package(OpenImageIO REQUIRED)
jishou_add_room(scheduler)
target_link_libraries(jishou_scheduler ${JISHOU_ROOM_SCOPE} jishou::roof jishou::detection jishou::engine
  PRIVATE PkgConfig::TOMLPP SQLite::SQLite3 OpenImageIO::OpenImageIO jishou::opencv embree TBB::tbb)
