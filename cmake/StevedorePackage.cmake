# The Debian package (docs/install.md): what a cell installs, where it goes, and what it needs.
#   tools/make-deb.sh   builds it (build/stevedore_<version>_<arch>.deb)
# The programs install under the package prefix (/usr: /usr/bin/stevedore, ...); the cell
# configuration is the one file under /etc, a conffile that upgrades keep when it was edited.
#
# Depends comes from the binaries: dpkg-shlibdeps maps every shared library they link to the
# Debian runtime package that ships it (libopencv-core406, libpcl-common1.13, libgrpc++1.51, ...),
# never a -dev package; the Python client adds what it imports.
include(GNUInstallDirs)

set(STEVEDORE_PACKAGE_PREFIX /usr)

# The Python client and the stubs it imports (tools/stevedore_client.py finds them at
# <prefix>/lib/stevedore/python when it runs as <prefix>/bin/stevedore-client).
install(PROGRAMS tools/stevedore_client.py DESTINATION ${CMAKE_INSTALL_BINDIR}
        RENAME stevedore-client)

# The unit starts the packaged daemon; deploy/stevedored.service names /usr/local/bin for an
# install by hand (its header).
file(READ ${PROJECT_SOURCE_DIR}/deploy/stevedored.service stevedore_unit)
string(REPLACE "/usr/local/bin/stevedored" "${STEVEDORE_PACKAGE_PREFIX}/bin/stevedored"
               stevedore_unit "${stevedore_unit}")
file(WRITE ${PROJECT_BINARY_DIR}/package/stevedored.service "${stevedore_unit}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                                       ${PROJECT_SOURCE_DIR}/deploy/stevedored.service)
install(FILES ${PROJECT_BINARY_DIR}/package/stevedored.service
        DESTINATION lib/systemd/system)
install(FILES deploy/cell.example.yaml DESTINATION /etc/stevedore RENAME cell.yaml)
install(FILES deploy/cell.example.yaml README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR} FILES_MATCHING PATTERN "*.md")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME stevedore)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX ${STEVEDORE_PACKAGE_PREFIX})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Container-unloading vision service: lidar scan to carton poses over gRPC and Modbus")
set(CPACK_PACKAGE_DESCRIPTION
    "Stevedore turns a SICK LMS4000 sweep of an open shipping container into the 6-DoF poses\n\
of the visible cartons and serves pick targets to the PLC (Modbus TCP) and the cell\n\
controller (gRPC). stevedored is the service (systemd unit stevedored.service, configuration\n\
/etc/stevedore/cell.yaml), stevedore the command-line tool, stevedore-client a Python client.")
set(CPACK_PACKAGE_CONTACT "Stevedore maintainers <maintainers@users.noreply.stevedore.example>")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # stevedore_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3, python3-grpcio, python3-protobuf")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/deploy/debian/conffiles
                                       ${PROJECT_SOURCE_DIR}/deploy/debian/postinst)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
include(CPack)
