# What `cmake --install` puts where (GNUInstallDirs), and the Debian package CPack makes of it:
# the program, its man page, the library and headers with a CMake package (find_package(hmcrad) gives
# hmcrad::core), the Python package, the licence and the citation.
include(CMakePackageConfigHelpers)

install(TARGETS hmcrad RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS hmcrad_assimp LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hmcrad)  # the mesh importer
install(TARGETS hmcrad_core EXPORT hmcradTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/hmcrad DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_BINARY_DIR}/generated/hmcrad/version.hpp ${PROJECT_BINARY_DIR}/generated/hmcrad/revision.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/hmcrad)

set(HMCRAD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/hmcrad)
install(EXPORT hmcradTargets NAMESPACE hmcrad:: DESTINATION ${HMCRAD_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/hmcradConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/hmcradConfig.cmake INSTALL_DESTINATION ${HMCRAD_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hmcradConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/hmcradConfig.cmake ${PROJECT_BINARY_DIR}/hmcradConfigVersion.cmake
        DESTINATION ${HMCRAD_CMAKE_DIR})

# Debian's python3 looks in PREFIX/lib/python3/dist-packages (/usr) and /usr/local/lib/python3.X/dist-packages.
set(HMCRAD_PYTHON_DIR lib/python3/dist-packages CACHE STRING "Where the Python package hmcrad goes, under the prefix")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/python/hmcrad DESTINATION ${HMCRAD_PYTHON_DIR}
        PATTERN __pycache__ EXCLUDE)

# The man page, from the program's own --help and --version.
find_program(HELP2MAN help2man)
if(HELP2MAN)
  add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/hmcrad.1
    COMMAND ${HELP2MAN} --no-info --no-discard-stderr --section 1
            --name "hierarchical Monte Carlo radiosity by photon shooting" --output ${PROJECT_BINARY_DIR}/hmcrad.1
            $<TARGET_FILE:hmcrad>
    DEPENDS hmcrad COMMENT "Man page (help2man)")
  add_custom_target(hmcrad_man ALL DEPENDS ${PROJECT_BINARY_DIR}/hmcrad.1)
  install(FILES ${PROJECT_BINARY_DIR}/hmcrad.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
else()
  message(STATUS "help2man not found: no man page (scripts/install-deps.sh installs it)")
endif()

install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/CITATION.cff
              ${PROJECT_SOURCE_DIR}/docs/results-format.md ${PROJECT_SOURCE_DIR}/docs/scene-format.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/hmcrad/config)

# cpack -G DEB in the build folder: hmcrad_VERSION_ARCH.deb. Dependencies are the Debian 12 runtime
# packages of the libraries linked in (scripts/install-deps.sh has their -dev names).
set(CPACK_PACKAGE_NAME hmcrad)
set(CPACK_PACKAGE_VENDOR "the hmcrad authors")
set(CPACK_PACKAGE_CONTACT "the hmcrad authors <hmcrad@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Hierarchical Monte Carlo radiosity by photon shooting (MPI, Embree, HDF5)")
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_GENERATOR DEB)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "libembree3-3, libopenmpi3, openmpi-bin, libhdf5-103-1, libopenexr-3-1-30, libimath-3-1-29, libpng16-16, libtomlplusplus3, libassimp5, libssl3, python3-numpy, python3-h5py")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
include(CPack)
