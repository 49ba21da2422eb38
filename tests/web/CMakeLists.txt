# The web viewer's tests (`umwelt web`): Node test files that start a real
# server, agents and gateways on 127.0.0.1:0 and drive Debian's chromium
# headless with playwright-core (pinned by package-lock.json here and
# installed by deploy/install-deps.sh --tests). Screenshots are kept in
# build/tests/web/artifacts.
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/playwright-core)
  message(WARNING "tests/web/node_modules is missing: run deploy/install-deps.sh "
                  "--tests; the web.* tests fail until then")
endif()
set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
set(web_tests web.LiveViewAndReplay=live.test.js web.Gateway=gateway.test.js
  web.TraceStrip=trace.test.js)
# The frame rate is a measurement of a release build, not of a sanitised one.
if(NOT UMWELT_SANITIZE)
  list(APPEND web_tests web.FrameRate64Agents256=perf.test.js)
endif()
foreach(test IN LISTS web_tests)
  string(REPLACE "=" ";" test ${test})
  list(GET test 0 name)
  list(GET test 1 file)
  add_test(NAME ${name}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run.sh ${PROJECT_BINARY_DIR}/bin
                   ${artifacts} ${file})
  # Chromium and the servers share the machine's two cores: one at a time.
  set_tests_properties(${name} PROPERTIES TIMEOUT 180 RESOURCE_LOCK chromium
                       LABELS browser)
  if(UMWELT_SANITIZE)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT UMWELT_SANITIZED=1)
  endif()
endforeach()
# Its slow-viewer test plays a 40000-tick session (about 10 s here, minutes
# on a loaded machine).
set_tests_properties(web.Gateway PROPERTIES TIMEOUT 300)
