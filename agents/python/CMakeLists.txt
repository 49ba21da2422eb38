# The Python example agent (umwelt_agent.py), a short program on the Python
# package `umwelt` (client/python). It runs from the package's build-tree
# copy, made by the target umwelt_python_stubs: --stubs <that dir> or
# UMWELT_PY_STUBS=<dir>; or with the package installed.
if(NOT DEFINED UMWELT_PY_PACKAGE_DIR)
  message(FATAL_ERROR "client/python must be added before agents/python")
endif()
set(UMWELT_PY_STUBS_DIR ${UMWELT_PY_PACKAGE_DIR})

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
