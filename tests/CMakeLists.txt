# One GoogleTest program per tests/*_test.cc. Tests that need the real motion capture read
# MOTIONSTYLE_DATA and skip with a message when it is absent; .ci/run makes it mandatory.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_library(motionstyle_test_support STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/test_data.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/support/synthetic_model.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/support/turn_classifier.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/support/streamed.cc)
target_include_directories(motionstyle_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(motionstyle_test_support PUBLIC motionstyle_engine GTest::gtest)
target_compile_definitions(motionstyle_test_support PRIVATE MOTIONSTYLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           MOTIONSTYLE_TEST_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}")
# The service's tests (server_*, client_*) start a real server in-process.
if(TARGET motionstyle_service)
  add_library(motionstyle_server_fixture STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/server_fixture.cc
              ${CMAKE_CURRENT_SOURCE_DIR}/support/server_process.cc)
  target_link_libraries(motionstyle_server_fixture PUBLIC motionstyle_service motionstyle_client motionstyle_test_support)
  # server_process.h runs the real motionstyle-server program.
  target_compile_definitions(motionstyle_server_fixture PRIVATE MOTIONSTYLE_SERVER_BIN="$<TARGET_FILE:motionstyle-server>")
  add_dependencies(motionstyle_server_fixture motionstyle-server)
endif()
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  if(name MATCHES "^(server|client)_" AND NOT TARGET motionstyle_server_fixture)
    continue()  # built without the service
  endif()
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE motionstyle_test_support GTest::gtest_main)
  if(name MATCHES "^(server|client)_")
    target_link_libraries(${name} PRIVATE motionstyle_server_fixture)
  endif()
  # Labelled by program, so a build of a few programs runs just theirs (ctest -L).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${name})
endforeach()
# The client's tests (and the crash test, whose callers are Clients) also link the client
# library and its command line's pieces.
foreach(name client_test client_server_test server_crash_test)
  if(TARGET ${name} AND TARGET motionstyle_client_cli)
    target_link_libraries(${name} PRIVATE motionstyle_client_cli)
  endif()
endforeach()
# The Python tests of the real binaries, from Debian's python3.
find_program(MOTIONSTYLE_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT MOTIONSTYLE_PYTHON3)
  message(FATAL_ERROR "the command line's and the viewer's tests need /usr/bin/python3 (deploy/install-deps.sh)")
endif()
# The command line as a user runs it (tests/cli_test.py) on the bundled clips; what it writes
# stays in cli_test/.
add_test(NAME cli COMMAND ${MOTIONSTYLE_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.py -v)
set_tests_properties(cli PROPERTIES TIMEOUT 300 ENVIRONMENT
  "MOTIONSTYLE_BIN=$<TARGET_FILE:motionstyle>;MOTIONSTYLE_EXAMPLES=${CMAKE_SOURCE_DIR}/examples;MOTIONSTYLE_CLI_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR}/cli_test")
# The HTML viewer (render --html) in headless Chromium through its DevTools protocol, with
# python3-websocket: the real binary on the bundled clips. It fails when the browser cannot
# start. Page, screenshots and Chromium's log stay in viewer_browser/.
add_test(NAME viewer_browser COMMAND ${MOTIONSTYLE_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_browser_test.py -v)
set_tests_properties(viewer_browser PROPERTIES TIMEOUT 120 ENVIRONMENT
  "MOTIONSTYLE_BIN=$<TARGET_FILE:motionstyle>;MOTIONSTYLE_EXAMPLES=${CMAKE_SOURCE_DIR}/examples;MOTIONSTYLE_VIEWER_TEST_DIR=${CMAKE_CURRENT_BINARY_DIR}/viewer_browser")
