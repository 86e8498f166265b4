# Install layout of the wrist-camera box and its Debian package (CPack DEB).
#
#   /usr/bin/teleaid                          the program (CMakeLists.txt: install(TARGETS))
#   /etc/teleaid/teleaid.toml                 the box's config: a dpkg conffile
#   /lib/systemd/system/teleaid.service       the unit
#   /lib/udev/rules.d/60-teleaid-gpio.rules   gpiochip devices to the gpio group
#   /usr/lib/sysusers.d/teleaid.conf          the teleaid user, in groups video and gpio
#   /usr/share/doc/teleaid/                   copyright, changelog.gz, the reference config,
#                                             examples/target.toml, examples/teleaid-telemetry.conf.example
#                                             (the drop-in that opens UDP for [telemetry])
#   /usr/share/man/man1/teleaid.1.gz          teleaid(1)
#   /usr/share/bash-completion/completions/teleaid
#
# `cmake --install build` (with DESTDIR=… for a scratch root) and `cpack -G DEB` in the build
# directory (→ teleaid_<version>_<arch>.deb) install the same files. The maintainer scripts
# (packaging/deb/) follow dh_installsystemd's snippets: deb-systemd-helper keeps the admin's
# enable/disable choice across upgrades, deb-systemd-invoke restarts on upgrade and stops
# before removal, purge removes /var/lib/teleaid.

# The box's layout: /usr unless the builder asked for another prefix.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()
include(GNUInstallDirs)

# The unit names the installed binary. The source file says /usr/bin (what the package has);
# the installed copy is written at install time for the prefix of that install, so a .deb
# (always /usr, below) can never carry a unit pointing at /usr/local.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS systemd/teleaid.service)
install(CODE "
  file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/systemd/teleaid.service\" unit)
  string(REPLACE \"ExecStart=/usr/bin/teleaid \" \"ExecStart=\${CMAKE_INSTALL_PREFIX}/bin/teleaid \" unit \"\${unit}\")
  file(WRITE \"\$ENV{DESTDIR}/lib/systemd/system/teleaid.service\" \"\${unit}\")
  message(STATUS \"Installing: \$ENV{DESTDIR}/lib/systemd/system/teleaid.service (ExecStart in \${CMAKE_INSTALL_PREFIX}/bin)\")
")
install(FILES systemd/60-teleaid-gpio.rules DESTINATION /lib/udev/rules.d)
install(FILES systemd/teleaid.sysusers DESTINATION lib/sysusers.d RENAME teleaid.conf)

# Debian's documentation files: copyright, the changelog and the man page gzipped with -9n
# (reproducible: no name, no time stamp).
set(TELEAID_PKG_DIR "${CMAKE_CURRENT_BINARY_DIR}/packaging")
add_custom_command(
  OUTPUT "${TELEAID_PKG_DIR}/changelog.gz" "${TELEAID_PKG_DIR}/teleaid.1.gz"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${TELEAID_PKG_DIR}"
  COMMAND sh -c "gzip -9n -c '${CMAKE_CURRENT_SOURCE_DIR}/packaging/deb/changelog' > '${TELEAID_PKG_DIR}/changelog.gz'"
  COMMAND sh -c "gzip -9n -c '${CMAKE_CURRENT_SOURCE_DIR}/docs/teleaid.1' > '${TELEAID_PKG_DIR}/teleaid.1.gz'"
  DEPENDS packaging/deb/changelog docs/teleaid.1
  VERBATIM)
add_custom_target(teleaid_package_docs ALL DEPENDS "${TELEAID_PKG_DIR}/changelog.gz" "${TELEAID_PKG_DIR}/teleaid.1.gz")
install(FILES packaging/deb/copyright "${TELEAID_PKG_DIR}/changelog.gz" DESTINATION share/doc/teleaid)
install(FILES firmware-config/target.toml systemd/teleaid-telemetry.conf.example DESTINATION share/doc/teleaid/examples)
install(FILES "${TELEAID_PKG_DIR}/teleaid.1.gz" DESTINATION share/man/man1)
install(FILES packaging/bash-completion/teleaid DESTINATION share/bash-completion/completions)
install(FILES packaging/deb/lintian-overrides DESTINATION share/lintian/overrides RENAME teleaid)

# dpkg marks nothing as a conffile by itself (debhelper would): list them.
file(WRITE "${TELEAID_PKG_DIR}/conffiles" "/etc/teleaid/teleaid.toml\n")
foreach(script preinst postinst prerm postrm)
  configure_file(packaging/deb/${script} "${TELEAID_PKG_DIR}/${script}" COPYONLY)
endforeach()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME teleaid)
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "machine-vision teleoperation aid for a wrist camera")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
       "teleaid finds a five-circle target in a robot wrist camera's video,\n"
       "computes its pose, and draws the pose error to a stored goal over the\n"
       "live picture on the operator's monitor. Runs as the systemd service\n"
       "teleaid.service, driven from a GPIO button panel.")
set(CPACK_PACKAGE_CONTACT "teleaid maintainers <teleaid-maintainers@example.org>")
# The package's prefix is /usr whatever the build directory's cache says (a first configure that
# failed early leaves /usr/local there).
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # teleaid_<version>_<arch>.deb
# CPack takes the architecture from `dpkg --print-architecture`, the build machine's; a cross
# build (cmake/toolchain-aarch64-linux-gnu.cmake) packages for its target's Debian architecture.
set(TELEAID_DEB_ARCH "")
if(CMAKE_CROSSCOMPILING)
  find_program(TELEAID_DPKG_ARCHITECTURE dpkg-architecture REQUIRED)
  execute_process(COMMAND ${TELEAID_DPKG_ARCHITECTURE} -t${CMAKE_LIBRARY_ARCHITECTURE} -qDEB_HOST_ARCH
                  OUTPUT_VARIABLE TELEAID_DEB_ARCH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
                  RESULT_VARIABLE arch_status)
  if(NOT arch_status EQUAL 0 OR TELEAID_DEB_ARCH STREQUAL "")
    message(FATAL_ERROR "dpkg-architecture knows no Debian architecture for '${CMAKE_LIBRARY_ARCHITECTURE}'")
  endif()
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE "${TELEAID_DEB_ARCH}")
endif()
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# Library dependencies from dpkg-shlibdeps (dpkg-dev, pulled in by build-essential), plus
# systemd for the unit, systemd-sysusers and udevadm; init-system-helpers for
# deb-systemd-helper and deb-systemd-invoke.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# procps: the unit's ExecReload is /bin/kill, which a minimal root does not have (the systemd
# test in tests/vm/ found `systemctl reload` failing with 203/EXEC there).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd, init-system-helpers (>= 1.54~), procps")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "console-setup-linux")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${TELEAID_PKG_DIR}/conffiles;${TELEAID_PKG_DIR}/preinst;${TELEAID_PKG_DIR}/postinst;${TELEAID_PKG_DIR}/prerm;${TELEAID_PKG_DIR}/postrm")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
# /etc and /lib are absolute install destinations on purpose (Debian's layout).
set(CPACK_WARN_ON_ABSOLUTE_INSTALL_DESTINATION OFF)
include(CPack)
