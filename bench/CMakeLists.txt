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
if(TARGET motionstyle_test_support)
  add_executable(style_quality ${CMAKE_CURRENT_SOURCE_DIR}/style_quality.cc)
  target_link_libraries(style_quality PRIVATE motionstyle_engine motionstyle_test_support)
endif()
