# The Python client: the package from python/motionstyle with the protocol's stubs generated
# from proto/ (protoc and Debian's grpc_python_plugin) into <build>/python/motionstyle/v1.
# Debian's /usr/bin/python3 is the interpreter: python3-grpcio and python3-protobuf live there.
find_program(MOTIONSTYLE_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT MOTIONSTYLE_PYTHON3 OR NOT GRPC_PYTHON_PLUGIN)
  message(FATAL_ERROR "the Python client needs /usr/bin/python3 and grpc_python_plugin (deploy/install-deps.sh)")
endif()
set(package ${CMAKE_CURRENT_BINARY_DIR}/motionstyle)
set(proto ${CMAKE_SOURCE_DIR}/proto/motionstyle/v1/style_service.proto)
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/motionstyle/*.py)
set(outputs ${package}/v1/style_service_pb2.py ${package}/v1/style_service_pb2_grpc.py ${package}/v1/__init__.py)
foreach(source ${sources})
  get_filename_component(name ${source} NAME)
  list(APPEND outputs ${package}/${name})
endforeach()
add_custom_command(
  OUTPUT ${outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${package}/v1
  COMMAND ${CMAKE_COMMAND} -E copy ${sources} ${package}/
  COMMAND protobuf::protoc --proto_path=${CMAKE_SOURCE_DIR}/proto --python_out=${CMAKE_CURRENT_BINARY_DIR}
          --grpc_out=${CMAKE_CURRENT_BINARY_DIR} --plugin=protoc-gen-grpc=${GRPC_PYTHON_PLUGIN} ${proto}
  COMMAND ${CMAKE_COMMAND} -E touch ${package}/v1/__init__.py
  DEPENDS ${sources} ${proto}
  COMMENT "Python client: package and stubs")
add_custom_target(motionstyle_python ALL DEPENDS ${outputs})

if(MOTIONSTYLE_BUILD_TESTS)
  add_test(NAME python_client
           COMMAND ${MOTIONSTYLE_PYTHON3} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/tests -v)
  set_tests_properties(python_client PROPERTIES TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};MOTIONSTYLE_SERVER=$<TARGET_FILE:motionstyle-server>;MOTIONSTYLE_EXAMPLES=${CMAKE_SOURCE_DIR}/examples")
endif()

# The Blender add-on bundles this package (blender/addon.cmake: its zip and its Blender test).
include(${CMAKE_SOURCE_DIR}/blender/addon.cmake)
