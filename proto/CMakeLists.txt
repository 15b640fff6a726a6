# C++ code generated from the .proto files into the build tree: motionstyle_proto links
# the service's messages and stubs, and the standard health-checking protocol's.
set(proto_files
    ${CMAKE_CURRENT_SOURCE_DIR}/motionstyle/v1/style_service.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto)
add_library(motionstyle_proto STATIC ${proto_files})
target_link_libraries(motionstyle_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set(generated ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${generated})
target_include_directories(motionstyle_proto PUBLIC ${generated})
protobuf_generate(TARGET motionstyle_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${generated})
protobuf_generate(TARGET motionstyle_proto LANGUAGE grpc GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=\$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} PROTOC_OUT_DIR ${generated})
# Generated code is not ours to keep warning-free.
target_compile_options(motionstyle_proto PRIVATE -w)

# The protocol's skeleton and rig options <-> the engine's types: shared by server and client.
add_library(motionstyle_wire STATIC ${CMAKE_CURRENT_SOURCE_DIR}/wire/skeleton_wire.cc)
target_include_directories(motionstyle_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/wire)
target_link_libraries(motionstyle_wire PUBLIC motionstyle_proto motionstyle_engine)
