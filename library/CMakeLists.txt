# jishou::library — codes, catalogue, template meshes and their I/O, rules, and the small
# shared utilities (errors, logging, atomic files, counter-based random numbers) every room uses.
jishou_add_room(library)
target_include_directories(jishou_library PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(jishou_library PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE tinyobjloader::tinyobjloader OpenSSL::Crypto)
