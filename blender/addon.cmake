# The Blender add-on (blender/motionstyle_addon), included from python/CMakeLists.txt after the
# Python client's target. <build>/blender/motionstyle_addon.zip is what a user installs
# (Preferences > Add-ons > Install...): the add-on package with this build's Python client and
# its generated stubs under motionstyle_addon/lib/motionstyle.
set(addon_stage ${CMAKE_BINARY_DIR}/blender/stage)
set(addon_zip ${CMAKE_BINARY_DIR}/blender/motionstyle_addon.zip)
file(GLOB addon_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/blender/motionstyle_addon/*.py)
set(client_files)
foreach(source ${sources})   # the client's modules, as python/CMakeLists.txt copies them
  get_filename_component(name ${source} NAME)
  list(APPEND client_files ${package}/${name})
endforeach()
set(stub_files ${package}/v1/__init__.py ${package}/v1/style_service_pb2.py ${package}/v1/style_service_pb2_grpc.py)
add_custom_command(
  OUTPUT ${addon_zip}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${addon_stage}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${addon_stage}/motionstyle_addon/lib/motionstyle/v1
  COMMAND ${CMAKE_COMMAND} -E copy ${addon_sources} ${addon_stage}/motionstyle_addon/
  COMMAND ${CMAKE_COMMAND} -E copy ${client_files} ${addon_stage}/motionstyle_addon/lib/motionstyle/
  COMMAND ${CMAKE_COMMAND} -E copy ${stub_files} ${addon_stage}/motionstyle_addon/lib/motionstyle/v1/
  COMMAND ${CMAKE_COMMAND} -E chdir ${addon_stage} ${CMAKE_COMMAND} -E tar cf ${addon_zip} --format=zip motionstyle_addon
  DEPENDS ${addon_sources} ${client_files} ${stub_files}
  COMMENT "Blender add-on: motionstyle_addon.zip")
add_custom_target(motionstyle_blender_addon ALL DEPENDS ${addon_zip})
add_dependencies(motionstyle_blender_addon motionstyle_python)

if(MOTIONSTYLE_BUILD_TESTS)
  # Debian's blender (deploy/install-deps.sh). Without it the test still exists and fails.
  find_program(MOTIONSTYLE_BLENDER blender)
  if(NOT MOTIONSTYLE_BLENDER)
    message(STATUS "blender not found: the blender_addon test will fail (deploy/install-deps.sh installs it)")
    set(blender_command blender)
  else()
    set(blender_command ${MOTIONSTYLE_BLENDER})
  endif()
  add_test(NAME blender_addon
           COMMAND ${blender_command} --background --factory-startup --python-exit-code 1
                   --python ${CMAKE_SOURCE_DIR}/blender/tests/test_addon.py)
  set_tests_properties(blender_addon PROPERTIES TIMEOUT 600 ENVIRONMENT
    "MOTIONSTYLE_ADDON_ZIP=${addon_zip};MOTIONSTYLE_SERVER=$<TARGET_FILE:motionstyle-server>;MOTIONSTYLE_EXAMPLES=${CMAKE_SOURCE_DIR}/examples")
endif()
