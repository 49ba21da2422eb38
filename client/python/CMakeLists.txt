# The Python package `umwelt` (docs/python.md). The build tree gets a copy
# of it with its gRPC stubs in ${CMAKE_CURRENT_BINARY_DIR}/lib, made by the
# package's own build step (setup.py build_py, which runs protoc and
# grpc_python_plugin on proto/), so that the tests, the examples, the
# benchmark and agents/python/umwelt_agent.py (--stubs <that dir>) import
# what `pip install --no-build-isolation ./client/python` installs. The
# stubs are never committed. Debian's interpreter: /usr/bin/python3 has
# python3-grpcio, python3-protobuf and python3-numpy.
set(UMWELT_PYTHON /usr/bin/python3 CACHE FILEPATH
    "The Python with Debian's grpcio, protobuf and numpy")
find_program(UMWELT_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(lib ${CMAKE_CURRENT_BINARY_DIR}/lib)
# For agents/python and agents/node, added after this folder.
set(UMWELT_PY_PACKAGE_DIR ${lib} CACHE INTERNAL "the umwelt package's build-tree copy")

file(GLOB_RECURSE py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/umwelt/*.py)
file(GLOB py_protos ${PROJECT_SOURCE_DIR}/proto/umwelt/v1/*.proto)
set(stamp ${lib}/umwelt/v1/umwelt_pb2_grpc.py)
add_custom_command(
  OUTPUT ${stamp}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${lib}
  COMMAND ${CMAKE_COMMAND} -E env
    PROTOC=$<TARGET_FILE:protobuf::protoc>
    GRPC_PYTHON_PLUGIN=${UMWELT_GRPC_PYTHON_PLUGIN}
    UMWELT_PROTO_DIR=${PROJECT_SOURCE_DIR}/proto
    ${UMWELT_PYTHON} setup.py --quiet build_py --build-lib ${lib}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  DEPENDS ${py_sources} ${py_protos} ${CMAKE_CURRENT_SOURCE_DIR}/setup.py
          ${PROJECT_SOURCE_DIR}/CMakeLists.txt protobuf::protoc
  COMMENT "setup.py build_py: the umwelt Python package and its umwelt.v1 stubs"
  VERBATIM)
# The name the agents' tests and the tools' docs build.
add_custom_target(umwelt_python_stubs ALL DEPENDS ${stamp})

if(UMWELT_BUILD_TESTS)
  # pytest against real servers (tests/conftest.py starts them from
  # UMWELT_SERVER_BIN). One CTest test per file; each test in them is
  # bounded (conftest.py), and Gymnasium's and PettingZoo's checkers run
  # where those packages are importable (PYTHONPATH passes through).
  set(pytest_env
    UMWELT_PY_PACKAGE=${lib}
    UMWELT_SERVER_BIN=$<TARGET_FILE:umwelt-server>
    UMWELT_CLI_BIN=$<TARGET_FILE:umwelt>
    UMWELT_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    PYTHONDONTWRITEBYTECODE=1)
  foreach(test
      Spaces=test_spaces
      Client=test_client
      Agent=test_agent
      Env=test_env
      VectorEnv=test_vector
      ParallelEnv=test_parallel
      GymnasiumAndPettingZooCheckers=test_checkers
      Examples=test_examples)
    string(REPLACE "=" ";" test ${test})
    list(POP_FRONT test name file)
    add_test(NAME PythonPackage.${name}
      COMMAND ${CMAKE_COMMAND} -E env ${pytest_env}
        ${UMWELT_PYTHON} -m pytest -q -p no:cacheprovider -rs
        ${CMAKE_CURRENT_SOURCE_DIR}/tests/${file}.py)
    set_tests_properties(PythonPackage.${name} PROPERTIES TIMEOUT 300)
  endforeach()
  # The install a user makes: a venv with Debian's packages, pip offline.
  add_test(NAME PythonPackage.InstallsIntoVenvOffline
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_test.sh
      --python ${UMWELT_PYTHON} --server-bin $<TARGET_FILE:umwelt-server>
      --work ${CMAKE_CURRENT_BINARY_DIR}/install-test)
  set_tests_properties(PythonPackage.InstallsIntoVenvOffline PROPERTIES TIMEOUT 300)
endif()
