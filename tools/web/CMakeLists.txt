# The web viewer's gateway (`umwelt web`): an HTTP server from Debian's
# cpp-httplib, the tick feeds and the recording library over the client
# library, and the page, compiled in.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# The page's files, embedded into a generated assets.cc. The chart library
# is npm's uPlot, pinned by package-lock.json here and installed into
# node_modules/ by deploy/install-deps.sh.
set(page ${CMAKE_CURRENT_SOURCE_DIR}/page)
set(uplot ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/uplot/dist)
set(asset_specs
  "/index.html|text/html|${page}/index.html"
  "/app.js|text/javascript|${page}/app.js"
  "/app.css|text/css|${page}/app.css"
  "/uPlot.iife.min.js|text/javascript|${uplot}/uPlot.iife.min.js"
  "/uPlot.min.css|text/css|${uplot}/uPlot.min.css")
set(asset_files "")
foreach(spec IN LISTS asset_specs)
  string(REPLACE "|" ";" parts "${spec}")
  list(GET parts 2 file)
  if(EXISTS ${file})
    list(APPEND asset_files ${file})
  else()
    message(WARNING "${file} is missing: run deploy/install-deps.sh "
                    "(npm ci in tools/web); `umwelt` cannot be built until then")
  endif()
endforeach()
set(manifest ${CMAKE_CURRENT_BINARY_DIR}/assets.txt)
list(JOIN asset_specs "\n" manifest_text)
file(CONFIGURE OUTPUT ${manifest} CONTENT "${manifest_text}\n")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/assets.cc
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/assets.cc
          -DMANIFEST=${manifest} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${asset_files} ${manifest} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the web viewer's page"
  VERBATIM)

add_library(umwelt_web STATIC
  gateway.cc
  meter.cc
  recording_library.cc
  session_feed.cc
  sse.cc
  trace_strip.cc
  web_commands.cc
  ${CMAKE_CURRENT_BINARY_DIR}/assets.cc)
target_include_directories(umwelt_web PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(umwelt_web
  PUBLIC umwelt_client umwelt_el CLI11::CLI11
  PRIVATE umwelt_record umwelt_wire spdlog::spdlog PkgConfig::HTTPLIB
          Threads::Threads umwelt_warnings)
umwelt_use_pch(umwelt_web)
