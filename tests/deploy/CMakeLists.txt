# The Debian package read back (dpkg-deb -f / -c); tools/clean-root-test.sh installs and runs it
# in a clean Debian root (.ci/run: it needs root, a mirror and minutes).
add_test(NAME deploy_package
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/package_test.py ${PROJECT_BINARY_DIR}
                 ${PROJECT_VERSION})
set_tests_properties(deploy_package PROPERTIES TIMEOUT 120)
add_test(NAME deploy_version
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/version_test.py ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR} ${PROJECT_VERSION})
set_tests_properties(deploy_version PROPERTIES TIMEOUT 120)
