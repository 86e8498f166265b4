# Cross-compiling teleaid for the wrist-camera box (arm64) on a Debian amd64 machine, with
# Debian's own cross toolchain (crossbuild-essential-arm64) and the :arm64 development packages
# installed through multiarch (dpkg --add-architecture arm64). scripts/build-arm64.sh installs
# both and uses this file:
#
#   cmake -S . -B build/arm64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake
#
# Multiarch puts the arm64 libraries in /usr/lib/aarch64-linux-gnu and shares /usr/include, so
# the "sysroot" is / itself: CMake's find_* search /usr/lib/aarch64-linux-gnu (from
# CMAKE_LIBRARY_ARCHITECTURE) and never the amd64 /usr/lib/x86_64-linux-gnu.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(TELEAID_CROSS_TRIPLET aarch64-linux-gnu)

set(CMAKE_C_COMPILER ${TELEAID_CROSS_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${TELEAID_CROSS_TRIPLET}-g++)
set(CMAKE_LIBRARY_ARCHITECTURE ${TELEAID_CROSS_TRIPLET})

# The cross libc (libc6-arm64-cross) lives in /usr/aarch64-linux-gnu; programs are the host's.
set(CMAKE_FIND_ROOT_PATH /usr/${TELEAID_CROSS_TRIPLET})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# pkg-config (libv4l2, libgpiod, libsystemd) reads the arm64 .pc files only: bookworm has no
# aarch64-linux-gnu-pkg-config wrapper unless dpkg-cross is installed.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${TELEAID_CROSS_TRIPLET}/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")

# Test discovery (gtest_discover_tests) and ctest run the arm64 binaries under qemu-user, with
# the loader and libc of libc6:arm64 (/lib/ld-linux-aarch64.so.1, multiarch), which the :arm64
# libraries come with. Not "-L /usr/aarch64-linux-gnu": that loader is the cross toolchain's
# libc6-arm64-cross, a different build of glibc from the multiarch libc.so.6 it then loads
# (bookworm: 2.36-8cross1 against 2.36-9+deb12u*), and with the two mixed fork() hangs in the child.
find_program(TELEAID_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
if(TELEAID_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR "${TELEAID_QEMU_AARCH64}")
endif()
