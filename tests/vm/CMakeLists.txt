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
