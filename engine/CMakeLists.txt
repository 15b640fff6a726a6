# The engine: a plain C++17 library on Eigen and OpenMP. One concept per source file;
# the public surface is include/motionstyle/*.h.
file(GLOB engine_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(motionstyle_engine STATIC ${engine_sources})
target_include_directories(motionstyle_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(motionstyle_engine
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings absl::inlined_vector OpenMP::OpenMP_CXX
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::SLEEF)
target_compile_definitions(motionstyle_engine PRIVATE
  MOTIONSTYLE_DEFAULT_MODEL="${MOTIONSTYLE_DEFAULT_MODEL}"
  MOTIONSTYLE_DEFAULT_NEUTRAL_PRIOR="${MOTIONSTYLE_DEFAULT_NEUTRAL_PRIOR}")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
  # The flags both command lines share, motionstyle's and motionstyle-client's: the rig's
  # (--map, --units, --up) and the styles' (--stance, one per --style).
  add_library(motionstyle_flags STATIC ${CMAKE_CURRENT_SOURCE_DIR}/cli/flags/rig_flags.cc
                                       ${CMAKE_CURRENT_SOURCE_DIR}/cli/flags/style_flags.cc)
  target_include_directories(motionstyle_flags PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli/flags)
  target_link_libraries(motionstyle_flags PUBLIC motionstyle_engine CLI11::CLI11)
  file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
  add_executable(motionstyle ${cli_sources})
  target_link_libraries(motionstyle PRIVATE motionstyle_engine motionstyle_flags CLI11::CLI11 nlohmann_json::nlohmann_json)
  # The HTML viewer (render --html): its page and Debian's three.js (libjs-three) embedded at
  # build time, so the binary writes self-contained pages wherever it runs.
  set(viewer_page ${CMAKE_CURRENT_SOURCE_DIR}/cli/viewer/viewer.html)
  set(three_js /usr/share/javascript/three/three.min.js)
  set(orbit_controls /usr/share/javascript/three/examples/js/controls/OrbitControls.js)
  set(three_licence /usr/share/doc/libjs-three/copyright)
  foreach(input ${three_js} ${orbit_controls} ${three_licence})
    if(NOT EXISTS ${input})
      message(FATAL_ERROR "render --html embeds ${input}, which is missing: install libjs-three (deploy/install-deps.sh)")
    endif()
  endforeach()
  set(viewer_assets ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc)
  set(embed_script ${CMAKE_CURRENT_SOURCE_DIR}/cli/viewer/embed_assets.cmake)
  add_custom_command(OUTPUT ${viewer_assets}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${viewer_assets} -DPAGE=${viewer_page} -DTHREE_JS=${three_js}
            -DORBIT_CONTROLS=${orbit_controls} -DLICENCE=${three_licence} -P ${embed_script}
    DEPENDS ${viewer_page} ${three_js} ${orbit_controls} ${three_licence} ${embed_script}
    COMMENT "Embedding the viewer page and three.js")
  target_sources(motionstyle PRIVATE ${viewer_assets})
  target_include_directories(motionstyle PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
endif()

if(MOTIONSTYLE_FUZZ)
  # The reader alone: its runs stay fast (the request fuzzer, server/fuzz, covers the rest).
  add_executable(bvh_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/bvh_fuzz.cc ${CMAKE_CURRENT_SOURCE_DIR}/src/bvh.cc
                        ${CMAKE_CURRENT_SOURCE_DIR}/src/durable_file.cc ${CMAKE_CURRENT_SOURCE_DIR}/src/read_file.cc)
  target_include_directories(bvh_fuzz PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_compile_options(bvh_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(bvh_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(bvh_fuzz PRIVATE Eigen3::Eigen absl::status absl::statusor absl::strings)
endif()
