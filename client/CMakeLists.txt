# The reference client: a library other C++ programs link (motionstyle::Client) and the
# motionstyle-client command line with the load test.
add_library(motionstyle_client STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/src/client.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/async_stylize_stream.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/channel_frames.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/latency_stats.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/src/metrics_scrape.cc)
target_include_directories(motionstyle_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(motionstyle_client PUBLIC motionstyle_wire gRPC::grpc++ motionstyle_engine)

# The command line's pieces, a library so tests/client_test.cc can test them.
add_library(motionstyle_client_cli STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/cli/args.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/cli/loadtest.cc)
target_include_directories(motionstyle_client_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(motionstyle_client_cli PUBLIC motionstyle_client nlohmann_json::nlohmann_json)

add_executable(motionstyle-client ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
target_link_libraries(motionstyle-client PRIVATE motionstyle_client_cli motionstyle_flags CLI11::CLI11 nlohmann_json::nlohmann_json
                      ${MOTIONSTYLE_ALLOCATOR})
include(GNUInstallDirs)
install(TARGETS motionstyle-client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
