# docker/Dockerfile built from a Debian bookworm base and run with podman: the image's server
# answers /healthz and its HEALTHCHECK, runs a small experiment, runs as a non-root user and
# keeps its files in the /data volume (scripts/container-test.sh). It builds the project once
# more inside the image, so it runs in the release pass only (CMakePresets.json leaves the
# label out of the sanitizer pass). Exit code 77 = skipped (podman missing, or no container
# can run here).
add_test(NAME container.image
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/container-test.sh
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# The longest test by far: a high COST makes ctest -j start it first, so that the other
# tests run beside it instead of after it.
set_tests_properties(container.image PROPERTIES LABELS container SKIP_RETURN_CODE 77
                                                TIMEOUT 1500 COST 10000)
