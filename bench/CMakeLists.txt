# One Google Benchmark program per bench/*_bench.cc; bench/RESULTS.md records what they print.
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE motionstyle_engine benchmark::benchmark)
endforeach()
# Figures that are measured, not timed (a plain program, no Google Benchmark): how much of
# the style the offline and the streamed converter keep, by the style distance (style_distance.h).
# It reads turns with the tests' pose-only turn classifier, so it is built with the tests.
# Issue 11's gesture figures (raised hands and waves under a walking style), measured too.
# Both read the dataset's takes through the tests' support library (test_data.h).
if(TARGET motionstyle_test_support)
  add_executable(style_quality ${CMAKE_CURRENT_SOURCE_DIR}/style_quality.cc)
  target_link_libraries(style_quality PRIVATE motionstyle_engine motionstyle_test_support)
  add_executable(gesture_quality ${CMAKE_CURRENT_SOURCE_DIR}/gesture_quality.cc)
  target_link_libraries(gesture_quality PRIVATE motionstyle_engine motionstyle_test_support)
endif()
# The server program under churn, from client processes, watched through its metrics; a
# bounded run is a test, the 10-minute one is recorded in RESULTS.md.
if(TARGET motionstyle_server_fixture AND TARGET motionstyle_client)
  add_executable(churn_soak ${CMAKE_CURRENT_SOURCE_DIR}/churn_soak.cc)
  target_link_libraries(churn_soak PRIVATE motionstyle_server_fixture motionstyle_client CLI11::CLI11)
  add_test(NAME churn_soak COMMAND churn_soak --seconds 45)
  set_tests_properties(churn_soak PROPERTIES TIMEOUT 180 LABELS churn_soak)
endif()
