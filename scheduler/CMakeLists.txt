# jishou::scheduler — building inputs, the oneTBB flow-graph run, the run
# ledger (SQLite) and the outputs (placements.json, roof.glb, roof.ifc, roof.city.json, reports, viewer).
jishou_add_room(scheduler)
target_link_libraries(jishou_scheduler ${JISHOU_ROOM_SCOPE} jishou::roof jishou::detection jishou::engine
  PRIVATE PkgConfig::TOMLPP SQLite::SQLite3 jishou::opencv embree TBB::tbb)
# viewer.html's assets (scripts/build_web.sh makes web/dist/viewer.js); JISHOU_WEB_DIR overrides at run time.
target_compile_definitions(jishou_scheduler PRIVATE JISHOU_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
