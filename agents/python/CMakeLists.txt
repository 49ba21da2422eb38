# The Python example agent (umwelt_agent.py). Its gRPC stubs are generated
# from proto/ at build time into ${CMAKE_CURRENT_BINARY_DIR}/gen and never
# committed: run the agent with --stubs <that dir> or UMWELT_PY_STUBS=<dir>.
# grpc_python_plugin comes from the same Debian package as grpc_cpp_plugin
# (protobuf-compiler-grpc).
find_program(UMWELT_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(UMWELT_PY_STUBS_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(py_protos world session umwelt)
set(py_proto_files)
set(py_stubs
  ${UMWELT_PY_STUBS_DIR}/umwelt/__init__.py
  ${UMWELT_PY_STUBS_DIR}/umwelt/v1/__init__.py)
foreach(stem ${py_protos})
  list(APPEND py_proto_files ${PROJECT_SOURCE_DIR}/proto/umwelt/v1/${stem}.proto)
  list(APPEND py_stubs
    ${UMWELT_PY_STUBS_DIR}/umwelt/v1/${stem}_pb2.py
    ${UMWELT_PY_STUBS_DIR}/umwelt/v1/${stem}_pb2_grpc.py)
endforeach()
list(TRANSFORM py_protos PREPEND umwelt/v1/ OUTPUT_VARIABLE py_proto_args)
list(TRANSFORM py_proto_args APPEND .proto)

# The modules import one another as `umwelt.v1.world_pb2`; the two
# __init__.py files make gen/ a regular package tree.
add_custom_command(
  OUTPUT ${py_stubs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${UMWELT_PY_STUBS_DIR}
  COMMAND protobuf::protoc
    --proto_path=${PROJECT_SOURCE_DIR}/proto
    --python_out=${UMWELT_PY_STUBS_DIR}
    --grpc_python_out=${UMWELT_PY_STUBS_DIR}
    --plugin=protoc-gen-grpc_python=${UMWELT_GRPC_PYTHON_PLUGIN}
    ${py_proto_args}
  COMMAND ${CMAKE_COMMAND} -E touch ${UMWELT_PY_STUBS_DIR}/umwelt/__init__.py
          ${UMWELT_PY_STUBS_DIR}/umwelt/v1/__init__.py
  DEPENDS ${py_proto_files} protobuf::protoc ${UMWELT_GRPC_PYTHON_PLUGIN}
  COMMENT "protoc --python_out, grpc_python_plugin: umwelt.v1 stubs for agents/python"
  VERBATIM)
add_custom_target(umwelt_python_stubs ALL DEPENDS ${py_stubs})

# For the mixed tests in agents/node.
set(UMWELT_PY_AGENT ${CMAKE_CURRENT_SOURCE_DIR}/umwelt_agent.py PARENT_SCOPE)
set(UMWELT_PY_STUBS_DIR ${UMWELT_PY_STUBS_DIR} PARENT_SCOPE)

if(UMWELT_BUILD_TESTS)
  # tests/agent_test.sh (see its header) runs one case for one agent: the
  # unit tests, or a run against a real server made by the real CLI.
  set(driver ${CMAKE_CURRENT_SOURCE_DIR}/tests/agent_test.sh
    --server-bin $<TARGET_FILE:umwelt-server> --cli $<TARGET_FILE:umwelt>
    --python ${CMAKE_CURRENT_SOURCE_DIR}/umwelt_agent.py ${UMWELT_PY_STUBS_DIR})
  foreach(test
      RngAndPolicy=unit
      PlaysSessionToTruncated=play
      CreatesItsOwnSession=create
      StopsWhenSessionClosed=closed
      RpcErrorsExit1=rpc-errors
      UsageErrorsExit2=usage
      CatchesUpWithRealtimeClock=realtime
      ResumesAfterLostConnection=resume
      StopsAtOnceWhileReconnecting=stop-reconnecting)
    string(REPLACE "=" ";" test ${test})
    list(POP_FRONT test name case)
    add_test(NAME PythonAgent.${name} COMMAND ${driver} ${case} python)
    set_tests_properties(PythonAgent.${name} PROPERTIES TIMEOUT 120)
  endforeach()
endif()
