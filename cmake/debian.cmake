# softarm_<version>_amd64.deb through CPack's DEB generator.
#
# Why CPack and not a debian/ directory: the install rules (cmake --install)
# already say where every file goes, the unit paths rewritten, configs in
# /etc/softarm; CPack packages exactly those, so the .deb and a
# `cmake --install --prefix /usr` cannot drift apart, and no second file list
# (debian/*.install) has to be kept. What dpkg adds on top is below: Depends
# from the linked shared libraries (dpkg-shlibdeps), the configs as conffiles,
# and the maintainer scripts in packaging/debian/.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME softarm)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Controller stack for a planar pneumatic soft arm (LCM daemons)")
set(CPACK_PACKAGE_DESCRIPTION "softarm-controller, softarm-valves, softarm-plant and softarm-recorder,
their configs in /etc/softarm, hardened systemd units running as the softarm user,
and the LCM message types (.lcm, Java jar, C++ headers) for other lab programs.")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "softarm maintainers <softarm@localhost>")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)           # softarm_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)            # Depends: from the binaries' NEEDED libraries
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "liblcm-dev, liblcm-java, lcm-spy")  # to build against / spy with the types
# The install code decides /etc, /lib/systemd/system from the prefix it runs
# with: the real one (/usr), the staging area as DESTDIR.
set(CPACK_SET_DESTDIR ON)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_OUTPUT_FILE_PREFIX ${PROJECT_BINARY_DIR}/dist)

# conffiles: every config softarm_install_config installs (dpkg keeps an
# edited one on upgrade and asks, or keeps it under --force-confold).
get_property(softarm_configs GLOBAL PROPERTY SOFTARM_CONFIG_FILES)
set(conffiles "")
foreach(name ${softarm_configs})
  string(APPEND conffiles "/etc/softarm/${name}\n")
endforeach()
file(WRITE ${PROJECT_BINARY_DIR}/debian/conffiles "${conffiles}")
configure_file(${PROJECT_SOURCE_DIR}/packaging/debian/postinst ${PROJECT_BINARY_DIR}/debian/postinst COPYONLY)
file(CHMOD ${PROJECT_BINARY_DIR}/debian/postinst PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE
  GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_BINARY_DIR}/debian/conffiles ${PROJECT_BINARY_DIR}/debian/postinst)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
