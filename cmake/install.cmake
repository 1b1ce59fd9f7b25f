# The installed package (docs/embedding.md, "Installing"): the public headers,
# the layers a robot program links, the `marie` command, the data files, and
# a CMake package with namespaced targets plus a pkg-config file.
include(CMakePackageConfigHelpers)

set(MARIE_INSTALLED_LAYERS marie_diagnostics marie_ir marie_runtime marie_grammar marie_compiler
                           marie_monitor marie_net)
install(TARGETS ${MARIE_INSTALLED_LAYERS} EXPORT marieTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS marie RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/marie DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp")
install(FILES ${CMAKE_BINARY_DIR}/include/marie/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/marie)
install(DIRECTORY stdlib_macros/ DESTINATION ${CMAKE_INSTALL_DATADIR}/marie/stdlib_macros)
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/marie/examples)

set(MARIE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/marie)
install(EXPORT marieTargets NAMESPACE marie:: DESTINATION ${MARIE_CMAKE_DIR})
configure_package_config_file(cmake/marieConfig.cmake.in ${CMAKE_BINARY_DIR}/marieConfig.cmake
                              INSTALL_DESTINATION ${MARIE_CMAKE_DIR}
                              PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/marieConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/marieConfig.cmake ${CMAKE_BINARY_DIR}/marieConfigVersion.cmake
        DESTINATION ${MARIE_CMAKE_DIR})

configure_file(cmake/marie.pc.in ${CMAKE_BINARY_DIR}/marie.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/marie.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
