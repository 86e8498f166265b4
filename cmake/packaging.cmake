# Install layout of the wrist-camera box and its Debian package (CPack DEB).
#
#   /usr/bin/teleaid                          the program (CMakeLists.txt: install(TARGETS))
#   /etc/teleaid/teleaid.toml, target.toml    config and target file: dpkg conffiles
#   /lib/systemd/system/teleaid.service       the unit
#   /lib/udev/rules.d/60-teleaid-gpio.rules   gpiochip devices to the gpio group
#   /usr/lib/sysusers.d/teleaid.conf          the teleaid user, in groups video and gpio
#   /usr/share/doc/teleaid/teleaid-telemetry.conf.example  the drop-in that opens UDP for [telemetry]
#
# `cmake --install build` (with DESTDIR=… for a scratch root) and `cpack -G DEB` in the build
# directory (→ teleaid_<version>_<arch>.deb) install the same files.

# The box's layout: /usr unless the builder asked for another prefix.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()
include(GNUInstallDirs)

# The unit names the installed binary; the source file says /usr/bin (what the package has),
# the installed copy follows the prefix.
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/systemd/teleaid.service" TELEAID_UNIT_TEXT)
string(REPLACE "ExecStart=/usr/bin/teleaid " "ExecStart=${CMAKE_INSTALL_FULL_BINDIR}/teleaid "
       TELEAID_UNIT_TEXT "${TELEAID_UNIT_TEXT}")
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/packaging/teleaid.service" CONTENT "${TELEAID_UNIT_TEXT}" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS systemd/teleaid.service)

install(FILES firmware-config/target.toml DESTINATION /etc/teleaid)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/packaging/teleaid.service" DESTINATION /lib/systemd/system)
install(FILES systemd/60-teleaid-gpio.rules DESTINATION /lib/udev/rules.d)
install(FILES systemd/teleaid.sysusers DESTINATION lib/sysusers.d RENAME teleaid.conf)
install(FILES systemd/teleaid-telemetry.conf.example DESTINATION /usr/share/doc/teleaid)

# dpkg marks nothing as a conffile by itself (debhelper would): list them.
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/packaging/conffiles" "/etc/teleaid/teleaid.toml\n/etc/teleaid/target.toml\n")
foreach(script postinst prerm postrm)
  configure_file(systemd/${script} "${CMAKE_CURRENT_BINARY_DIR}/packaging/${script}" COPYONLY)
endforeach()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME teleaid)
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "machine-vision teleoperation aid for a wrist camera")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
       "teleaid finds a five-circle target in a robot wrist camera's video, computes its pose, and\n"
       "draws the pose error to a stored goal over the live picture on the operator's monitor.\n"
       "Runs as the systemd service teleaid.service, driven from a GPIO button panel.")
set(CPACK_PACKAGE_CONTACT "teleaid maintainers <teleaid@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX "${CMAKE_INSTALL_PREFIX}")
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # teleaid_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# Library dependencies from dpkg-shlibdeps (dpkg-dev, pulled in by build-essential), plus
# systemd for the unit, systemd-sysusers and udevadm.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "console-setup-linux")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${CMAKE_CURRENT_BINARY_DIR}/packaging/conffiles;${CMAKE_CURRENT_BINARY_DIR}/packaging/postinst;${CMAKE_CURRENT_BINARY_DIR}/packaging/prerm;${CMAKE_CURRENT_BINARY_DIR}/packaging/postrm")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
# /etc and /lib are absolute install destinations on purpose (Debian's layout).
set(CPACK_WARN_ON_ABSOLUTE_INSTALL_DESTINATION OFF)
include(CPack)
