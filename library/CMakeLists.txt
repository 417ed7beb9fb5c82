# jishou::library — codes, catalogue, template meshes and their I/O, rules, and the small
# shared utilities (errors, logging, atomic files, counter-based random numbers) every room uses.
jishou_add_room(library)
# tinyobjloader's double build (TINYOBJLOADER_USE_DOUBLE): survey-size OBJ coordinates keep mm.
# Never link the float build beside it: both define the same tinyobj:: symbols.
find_package(TinyGLTF REQUIRED)
target_link_libraries(jishou_library PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE tinyobjloader::tinyobjloader_double TinyGLTF::TinyGLTF OpenSSL::Crypto TBB::tbb)
