# jishou::scheduler — the oneTBB flow-graph run, the run ledger, Slurm.
jishou_add_room(scheduler)
target_link_libraries(jishou_scheduler ${JISHOU_ROOM_SCOPE} jishou::engine)
