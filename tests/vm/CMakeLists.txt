# The whole service on a real Linux kernel in a VM: vivid (V4L2), vfb (fbdev) and gpio-sim (GPIO)
# under qemu, with Debian bookworm's kernel. Needs root the first time (it installs the VM's
# packages with apt-get); skips (77) only where qemu cannot run at all. See tests/vm/README.md.
add_test(NAME vm_service
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-vm-test.sh $<TARGET_FILE:teleaid> ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(vm_service PROPERTIES
  TIMEOUT 900
  SKIP_RETURN_CODE 77
  # Boots a VM and builds a kernel module: alone, so the rest of the suite does not slow it down.
  RUN_SERIAL TRUE
  LABELS vm)

# The .deb under a real systemd as PID 1 (issue 13): a debootstrapped bookworm root booted on the
# same kernel; cpack makes the package in this build directory (needs the teleaid and
# teleaid_package_docs targets built). Root and the Debian archive; skips (77) without them.
add_test(NAME vm_systemd
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run-systemd-test.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(vm_systemd PROPERTIES
  TIMEOUT 900
  SKIP_RETURN_CODE 77
  RUN_SERIAL TRUE
  LABELS vm)
