# The Python examples of docs/python.md (examples/run_service.py, examples/read_run.py)
# against the real granular-server: a small run launched, downloaded, its Figs. 2 and 4
# redrawn from the snapshots and checked against the served texture, and the check shown to
# fail on tampered numbers. Exit code 77 = skipped (the Python lacks h5py, matplotlib, numpy
# or requests; Debian: python3-h5py python3-matplotlib python3-numpy python3-requests).
# Debian's /usr/bin/python3 first: it has the Debian packages, a python3 earlier in PATH may not.
find_program(GRANULAR_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(GRANULAR_PYTHON3 NAMES python3)
if(GRANULAR_PYTHON3)
  add_test(NAME examples.python
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python_examples.sh
                   $<TARGET_FILE:granular-server> ${GRANULAR_PYTHON3}
                   ${PROJECT_SOURCE_DIR}/examples)
  set_tests_properties(examples.python PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
                                                  LABELS examples)
else()
  message(STATUS "python3 not found: the examples.python test is not registered")
endif()
