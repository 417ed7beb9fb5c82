# jishou::roof — the roof model and its components found from the survey cloud alone: the top
# surface, the footprint, the parametric roof fit and model selection, the ridge walk and the slot
# rules that turn bumps on the ridges and under the eaves into detections.
jishou_add_room(roof)
target_link_libraries(jishou_roof PUBLIC jishou::engine jishou::library PRIVATE jishou::opencv TBB::tbb)
