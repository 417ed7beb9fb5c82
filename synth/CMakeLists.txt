# jishou::synth — everything synthetic and the truth evaluation: the starter library's invented
# template shapes, synthetic buildings and complexes (`jishou synth`, photos included), registration
# cases (`jishou bench-gen`), detector fixture weights, and the scoring of a run against truth.json.
# Linked only by tools/, tests/ and perf/; no production room includes it.
jishou_add_room(synth)
target_link_libraries(jishou_synth PUBLIC jishou::detection jishou::engine jishou::library
  PRIVATE embree TBB::tbb)
