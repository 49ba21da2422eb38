# All generated protobuf and gRPC code lives in this one target, with the
# generated umwelt/version.h: the wire (umwelt.v1), the sweep spec
# (umwelt.sweep.v1, a tool's config schema) and gRPC's health protocol.
set(UMWELT_PROTOS
  ${CMAKE_CURRENT_SOURCE_DIR}/umwelt/v1/world.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/umwelt/v1/session.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/umwelt/v1/umwelt.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/umwelt/v1/recording.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/umwelt/sweep/v1/sweep.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
configure_file(version.h.in ${gen_dir}/umwelt/version.h @ONLY)
set(gen_srcs)
foreach(proto ${UMWELT_PROTOS})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${proto})
  string(REGEX REPLACE "\\.proto$" "" stem ${rel})
  set(outs ${gen_dir}/${stem}.pb.cc ${gen_dir}/${stem}.pb.h
           ${gen_dir}/${stem}.grpc.pb.cc ${gen_dir}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${gen_dir}
      --grpc_out=${gen_dir}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${rel}
    DEPENDS ${proto} protobuf::protoc gRPC::grpc_cpp_plugin
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    COMMENT "protoc ${rel}")
  list(APPEND gen_srcs ${outs})
endforeach()

add_library(umwelt_proto STATIC ${gen_srcs})
target_include_directories(umwelt_proto SYSTEM PUBLIC ${gen_dir})
target_link_libraries(umwelt_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

# The descriptor set of every message, for tools and for recordings.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/umwelt.desc
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
    --include_imports --descriptor_set_out=${CMAKE_CURRENT_BINARY_DIR}/umwelt.desc
    umwelt/v1/umwelt.proto umwelt/v1/recording.proto
  DEPENDS ${UMWELT_PROTOS}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
add_custom_target(umwelt_proto_descriptor ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/umwelt.desc)

umwelt_add_pch_targets()
