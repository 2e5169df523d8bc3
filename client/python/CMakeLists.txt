# The Python client's tests (client/python/tests, pytest): a real motionprior-server of this build with the
# shipped models on an ephemeral loopback port, the example included. Debian's interpreter, not the first python3
# on PATH: python3-grpcio, python3-protobuf, python3-numpy, python3-matplotlib and python3-pytest
# (deploy/setup.sh) live in it. The stubs are generated into this build folder, and neither bytecode nor pytest's
# cache is written into the source tree.
set(MOTIONPRIOR_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with Debian's python3-grpcio et al.")
add_test(NAME python_client_test
         COMMAND ${MOTIONPRIOR_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
set_tests_properties(python_client_test PROPERTIES
  ENVIRONMENT "MOTIONPRIOR_SERVER=$<TARGET_FILE:motionprior-server>;MOTIONPRIOR_REPO=${PROJECT_SOURCE_DIR};MOTIONPRIOR_STUBS_DIR=${CMAKE_CURRENT_BINARY_DIR}/stubs;PYTHONDONTWRITEBYTECODE=1"
  # About 40 s on a loaded 2-core machine (the model loads twice: the session's server and the TLS one).
  TIMEOUT 300
  LABELS python)
