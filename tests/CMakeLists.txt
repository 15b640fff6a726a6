# One GoogleTest program per tests/*_test.cc. Tests that need the real motion capture read
# MOTIONSTYLE_DATA and skip with a message when it is absent; .ci/run makes it mandatory.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_library(motionstyle_test_support STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/test_data.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/support/synthetic_model.cc
            ${CMAKE_CURRENT_SOURCE_DIR}/support/turn_classifier.cc)
target_include_directories(motionstyle_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(motionstyle_test_support PUBLIC motionstyle_engine GTest::gtest)
target_compile_definitions(motionstyle_test_support PRIVATE MOTIONSTYLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE motionstyle_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
