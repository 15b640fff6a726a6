# The engine: a plain C++17 library on Eigen and OpenMP. One concept per source file;
# the public surface is include/motionstyle/*.h.
file(GLOB engine_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(motionstyle_engine STATIC ${engine_sources})
target_include_directories(motionstyle_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(motionstyle_engine
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings OpenMP::OpenMP_CXX
  PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(motionstyle_engine PRIVATE
  MOTIONSTYLE_DEFAULT_MODEL="${MOTIONSTYLE_DEFAULT_MODEL}")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
  file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
  add_executable(motionstyle ${cli_sources})
  target_link_libraries(motionstyle PRIVATE motionstyle_engine CLI11::CLI11 nlohmann_json::nlohmann_json)
endif()

if(MOTIONSTYLE_FUZZ)
  # The reader alone, instrumented; the rest of the engine is not what is being fuzzed.
  add_executable(bvh_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/bvh_fuzz.cc ${CMAKE_CURRENT_SOURCE_DIR}/src/bvh.cc
                        ${CMAKE_CURRENT_SOURCE_DIR}/src/durable_file.cc)
  target_include_directories(bvh_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(bvh_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(bvh_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(bvh_fuzz PRIVATE Eigen3::Eigen absl::status absl::statusor absl::strings)
endif()
