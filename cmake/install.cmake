# Installation and packaging (issue 15 item 2):
#   cmake --install build --prefix /opt/qcar
#     bin/                       qcar, qcar-plant, qcar-road, qcar-controller, qcar-recorder, qcar-replay, qcar-live
#     share/qcar/                qcar_profiles.xml (found by the binaries as <bin>/../share/qcar/), rig-parameters.toml
#     share/qcar/idl/qcar.idl    the topic types
#     share/qcar/examples/       controller-plugin/ (out-of-tree plugin project), scenarios/
#     include/qcar/sdk/          the control-law SDK (law.h C ABI, law.hpp, hook.hpp)
#     lib/cmake/qcar/            find_package(qcar [COMPONENTS sdk]) -> target qcar::sdk
#     lib/qcar/laws/             plugins shipped with qcar (the loader's directory for a bare name)
#   cd build && cpack -G DEB     qcar_<version>_<arch>.deb, prefix /usr
include(CMakePackageConfigHelpers)

set(QCAR_INSTALL_CMAKEDIR lib/cmake/qcar)
set(QCAR_INSTALL_LAWDIR lib/qcar/laws)  # literal lib/: the loader looks in <bin>/../lib/qcar/laws

install(TARGETS qcar qcar-plant qcar-road qcar-controller qcar-recorder qcar-replay qcar-live
        RUNTIME DESTINATION bin COMPONENT runtime)
install(FILES "${PROJECT_SOURCE_DIR}/idl/qcar_profiles.xml" "${PROJECT_SOURCE_DIR}/config/rig-parameters.toml"
        DESTINATION share/qcar COMPONENT runtime)
install(FILES "${PROJECT_SOURCE_DIR}/idl/qcar.idl" DESTINATION share/qcar/idl COMPONENT sdk)
install(TARGETS qcar_law_hook LIBRARY DESTINATION ${QCAR_INSTALL_LAWDIR} COMPONENT runtime)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/docs/examples/" DESTINATION share/qcar/examples/scenarios
        COMPONENT runtime FILES_MATCHING PATTERN "*.toml")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/examples/controller-plugin" DESTINATION share/qcar/examples COMPONENT sdk)

# The SDK: headers and the CMake package.
install(DIRECTORY "${PROJECT_SOURCE_DIR}/controller/sdk/include/qcar" DESTINATION include COMPONENT sdk)
install(TARGETS qcar_sdk EXPORT qcarTargets COMPONENT sdk)
install(EXPORT qcarTargets NAMESPACE qcar:: DESTINATION ${QCAR_INSTALL_CMAKEDIR} COMPONENT sdk)
configure_package_config_file("${CMAKE_CURRENT_LIST_DIR}/qcarConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/cmake/qcarConfig.cmake"
  INSTALL_DESTINATION ${QCAR_INSTALL_CMAKEDIR}
  PATH_VARS QCAR_INSTALL_LAWDIR)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/cmake/qcarConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES "${PROJECT_BINARY_DIR}/cmake/qcarConfig.cmake" "${PROJECT_BINARY_DIR}/cmake/qcarConfigVersion.cmake"
        DESTINATION ${QCAR_INSTALL_CMAKEDIR} COMPONENT sdk)

# Debian package: everything above under /usr; the run-time dependencies
# (Fast DDS, SUNDIALS, Ceres, ...) from dpkg-shlibdeps.
set(CPACK_PACKAGE_NAME qcar)
set(CPACK_PACKAGE_VENDOR "qcar")
set(CPACK_PACKAGE_CONTACT "qcar maintainers <qcar@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "1/4-car active-suspension rig: simulation, PA design, DDS co-simulation, control-law SDK")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_STRIP_FILES ON)
include(CPack)
