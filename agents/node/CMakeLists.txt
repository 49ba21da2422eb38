# The Node.js example agent (umwelt-agent.js). It loads proto/ at run time
# with @grpc/proto-loader; its npm dependencies are pinned by
# package-lock.json and installed into node_modules/ (git-ignored) by
# deploy/install-deps.sh, which runs `npm ci` here. Nothing is built.
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/@grpc/grpc-js)
  message(WARNING "agents/node/node_modules is missing: run deploy/install-deps.sh; "
                  "the NodeAgent.* tests fail until then")
endif()

if(UMWELT_BUILD_TESTS)
  if(NOT DEFINED UMWELT_PY_STUBS_DIR)
    message(FATAL_ERROR "agents/CMakeLists.txt must add python before node "
                        "(the mixed tests use the Python agent)")
  endif()
  # The driver and its checks are shared with the Python agent's tests.
  set(driver ${PROJECT_SOURCE_DIR}/agents/python/tests/agent_test.sh
    --server-bin $<TARGET_FILE:umwelt-server> --cli $<TARGET_FILE:umwelt>
    --python ${UMWELT_PY_AGENT} ${UMWELT_PY_STUBS_DIR}
    --node ${CMAKE_CURRENT_SOURCE_DIR}/umwelt-agent.js)
  foreach(test
      NodeAgent.RngAndPolicy=unit=node
      NodeAgent.PlaysSessionToTruncated=play=node
      NodeAgent.CreatesItsOwnSession=create=node
      NodeAgent.StopsWhenSessionClosed=closed=node
      NodeAgent.RpcErrorsExit1=rpc-errors=node
      NodeAgent.UsageErrorsExit2=usage=node
      NodeAgent.CatchesUpWithRealtimeClock=realtime=node
      NodeAgent.ResumesAfterLostConnection=resume=node
      NodeAgent.StopsAtOnceWhileReconnecting=stop-reconnecting=node
      # The Python and the Node agent in one lockstep session (agents: 2).
      PythonNodeAgents.ShareLockstepSession=mixed
      # Equal seeds, equal worlds: both agents make the same choices.
      PythonNodeAgents.SameSeedSameChoices=same-choices)
    string(REPLACE "=" ";" test ${test})
    list(POP_FRONT test name case)
    add_test(NAME ${name} COMMAND ${driver} ${case} ${test})
    set_tests_properties(${name} PROPERTIES TIMEOUT 120)
  endforeach()
endif()
