# motionstyle-server: the gRPC StyleService over the engine. Everything but main() is the
# motionstyle_service library, so the tests start the same server in-process.
add_library(motionstyle_service STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/channel_layout.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/logging.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/metrics.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/server.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/style_service.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/style_store.cc)
target_include_directories(motionstyle_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(motionstyle_service
  PUBLIC motionstyle_engine motionstyle_wire gRPC::grpc++ gRPC::grpc++_reflection
         prometheus-cpp::core prometheus-cpp::pull spdlog::spdlog
  PRIVATE absl::time nlohmann_json::nlohmann_json)

add_executable(motionstyle-server ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
target_link_libraries(motionstyle-server PRIVATE motionstyle_service CLI11::CLI11 ${MOTIONSTYLE_ALLOCATOR})

# The request path fuzzed in process: bytes -> RegisterStyle calls and Stylize streams on the
# real service and the bundled model (fuzz/request_fuzz.cc says how to run it).
if(MOTIONSTYLE_FUZZ)
  add_executable(request_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/request_fuzz.cc)
  target_link_libraries(request_fuzz PRIVATE motionstyle_service)
  target_compile_definitions(request_fuzz PRIVATE MOTIONSTYLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_compile_options(request_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(request_fuzz PRIVATE -fsanitize=fuzzer)
endif()

# The engine's DefaultModelPath() falls back to <prefix>/share/motionstyle/default.safetensors
# (/usr/local by default) when the source tree's model is not there, so an installed server
# starts without --model.
include(GNUInstallDirs)
install(TARGETS motionstyle-server RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${MOTIONSTYLE_DEFAULT_MODEL} DESTINATION ${CMAKE_INSTALL_DATADIR}/motionstyle
        RENAME default.safetensors)
install(FILES ${MOTIONSTYLE_DEFAULT_NEUTRAL_PRIOR} DESTINATION ${CMAKE_INSTALL_DATADIR}/motionstyle
        RENAME neutral_walk.bvh)
