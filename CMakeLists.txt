cmake_minimum_required(VERSION 3.25)
project(teleaid VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(TELEAID_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TELEAID_TSAN "Build with ThreadSanitizer" OFF)
option(TELEAID_FUZZ "Build the libFuzzer targets of tests/fuzz/ (clang; ASan and UBSan; scripts/fuzz.sh)" OFF)
option(TELEAID_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TELEAID_BUILD_BENCH "Build the Google Benchmark programs" ON)
# The eval-sample (an independent renderer's frames with truth, docs/DESIGN.md "Testing without
# the box") is given to the project outside this repository: -DTELEAID_SHARED_DIR=DIR (or the
# environment variable of that name) names the folder holding eval-sample/; without it the
# cross-check tests skip.
set(TELEAID_SHARED_DIR "$ENV{TELEAID_SHARED_DIR}" CACHE PATH
    "The folder holding eval-sample/ (for the cross-check tests; empty: they skip)")

add_compile_options(-Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 false positives inside libstdc++'s std::string/vector at -O3 (GCC PR 105329, 105651).
  add_compile_options(-Wno-restrict -Wno-stringop-overread)
endif()
if(TELEAID_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TELEAID_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TELEAID_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TELEAID_TSAN)
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)

# firmware-config/teleaid.toml is compiled in as the embedded default.
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/firmware-config/teleaid.toml" TELEAID_DEFAULT_CONFIG_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS firmware-config/teleaid.toml)
configure_file(src/config/default_config_text.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/generated/default_config_text.cpp" @ONLY)

find_package(PkgConfig REQUIRED)
find_package(spdlog REQUIRED)
pkg_check_modules(LIBV4L2 REQUIRED IMPORTED_TARGET libv4l2)
pkg_check_modules(LIBGPIOD REQUIRED IMPORTED_TARGET libgpiod)
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_package(ZLIB REQUIRED)
# Boost.Math (header-only): the t distribution of trial mode's statistics.
find_package(Boost 1.74 REQUIRED)

# One folder per module under src/ (docs/DESIGN.md "Layering"). Files that talk to a device are
# named for it (v4l2_*, fbdev_*, gpio_*, systemd_*) and go into teleaid_devices with the device
# factories (src/devices/); everything else is pure code over views and plain structs and goes
# into teleaid_core, which includes no device headers.
set(TELEAID_STAGES image geometry vision sim track display input goal calib trials capture service telemetry pipeline config devices)
set(TELEAID_CORE_SOURCES "${CMAKE_CURRENT_BINARY_DIR}/generated/default_config_text.cpp")
set(TELEAID_DEVICE_SOURCES)
foreach(stage IN LISTS TELEAID_STAGES)
  file(GLOB stage_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/${stage}/*.cpp")
  foreach(f IN LISTS stage_sources)
    get_filename_component(name "${f}" NAME)
    if(stage STREQUAL "devices" OR name MATCHES "^(v4l2|fbdev|gpio|systemd)_")
      list(APPEND TELEAID_DEVICE_SOURCES "${f}")
    else()
      list(APPEND TELEAID_CORE_SOURCES "${f}")
    endif()
  endforeach()
endforeach()

add_library(teleaid_core STATIC ${TELEAID_CORE_SOURCES})
target_include_directories(teleaid_core PUBLIC include)
target_link_libraries(teleaid_core PUBLIC Eigen3::Eigen Threads::Threads spdlog::spdlog
                      PRIVATE tomlplusplus::tomlplusplus PNG::PNG ZLIB::ZLIB Boost::headers)
target_compile_definitions(teleaid_core PUBLIC EIGEN_MPL2_ONLY)

add_library(teleaid_devices STATIC ${TELEAID_DEVICE_SOURCES})
target_link_libraries(teleaid_devices PUBLIC teleaid_core
                      PRIVATE PkgConfig::LIBV4L2 PkgConfig::LIBGPIOD PkgConfig::LIBSYSTEMD)

file(GLOB TELEAID_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
add_executable(teleaid ${TELEAID_APP_SOURCES})
target_include_directories(teleaid PRIVATE src/app)
target_compile_definitions(teleaid PRIVATE TELEAID_VERSION="${PROJECT_VERSION}")
target_link_libraries(teleaid PRIVATE teleaid_devices teleaid_core)
install(TARGETS teleaid RUNTIME DESTINATION bin)
# The box's config becomes /etc/teleaid/teleaid.toml; the embedded default is the documented
# reference beside it.
install(FILES firmware-config/box.toml DESTINATION /etc/teleaid RENAME teleaid.toml)
install(FILES firmware-config/teleaid.toml DESTINATION /usr/share/doc/teleaid RENAME teleaid.reference.toml)
# Install layout, the systemd unit, the udev rule and the Debian package (CPack).
include(cmake/packaging.cmake OPTIONAL)

if(TELEAID_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB TELEAID_TEST_SOURCES CONFIGURE_DEPENDS tests/test_*.cpp tests/support/*.cpp)
  add_executable(teleaid_tests ${TELEAID_TEST_SOURCES})
  target_link_libraries(teleaid_tests PRIVATE teleaid_devices teleaid_core PNG::PNG GTest::gtest GTest::gtest_main)
  # The tests run the teleaid executable themselves (execv, popen). Cross-compiled, they run under
  # CMAKE_CROSSCOMPILING_EMULATOR (qemu-user), whose guest cannot execve another arm64 binary
  # without binfmt_misc: they run a host shell script beside it that starts it under the emulator.
  set(TELEAID_TEST_BINARY "$<TARGET_FILE:teleaid>")
  if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
    list(JOIN CMAKE_CROSSCOMPILING_EMULATOR "' '" emulator_words)
    set(TELEAID_TEST_BINARY "$<TARGET_FILE_DIR:teleaid>/teleaid-emulated")
    file(GENERATE OUTPUT "${TELEAID_TEST_BINARY}"
         CONTENT "#!/bin/sh\nexec '${emulator_words}' '$<TARGET_FILE:teleaid>' \"$@\"\n"
         FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endif()
  target_compile_definitions(teleaid_tests PRIVATE
    TELEAID_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    TELEAID_SHARED_DIR="${TELEAID_SHARED_DIR}"
    TELEAID_BINARY="${TELEAID_TEST_BINARY}"
    TELEAID_DEB_ARCH="${TELEAID_DEB_ARCH}"
    TELEAID_VERSION="${PROJECT_VERSION}")
  target_include_directories(teleaid_tests PRIVATE tests)
  add_dependencies(teleaid_tests teleaid)
  include(GoogleTest)
  # Cross-compiled, the test list is read when ctest runs (under the emulator), never at build
  # time, so building needs no emulator.
  set(discovery_mode POST_BUILD)
  if(CMAKE_CROSSCOMPILING)
    set(discovery_mode PRE_TEST)
  endif()
  gtest_discover_tests(teleaid_tests DISCOVERY_MODE ${discovery_mode} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  # The module layering of docs/DESIGN.md "Layering", from the #include lines.
  find_program(TELEAID_PYTHON3 python3 REQUIRED)
  add_test(NAME Layering.IncludesPointDownward
           COMMAND ${TELEAID_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_layers.py ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(Layering.IncludesPointDownward PROPERTIES LABELS "layering" TIMEOUT 60)
  # The whole service on a real kernel in a VM (vivid, vfb, gpio-sim).
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/tests/vm/CMakeLists.txt")
    add_subdirectory(tests/vm)
  endif()
endif()

if(TELEAID_FUZZ)
  # One target per file reader (tests/fuzz/README.md); their seed corpora are tests/fuzz/corpus/<name>/.
  file(GLOB TELEAID_FUZZ_SOURCES CONFIGURE_DEPENDS tests/fuzz/fuzz_*.cpp)
  foreach(f IN LISTS TELEAID_FUZZ_SOURCES)
    get_filename_component(name "${f}" NAME_WE)
    add_executable(${name} ${f})
    target_link_libraries(${name} PRIVATE teleaid_core)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

if(TELEAID_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_vision bench/bench_vision.cpp)
    target_link_libraries(bench_vision PRIVATE teleaid_core benchmark::benchmark)
    add_executable(bench_display bench/bench_display.cpp)
    target_link_libraries(bench_display PRIVATE teleaid_core benchmark::benchmark)
  else()
    message(STATUS "Google Benchmark not found: bench/ not built")
  endif()
  # Calibration side by side with OpenCV's calibrateCamera (issue 8), only where Debian's
  # libopencv-dev is installed: teleaid itself never needs OpenCV, nor does CI.
  find_package(OpenCV QUIET COMPONENTS core calib3d)
  if(OpenCV_FOUND)
    add_executable(bench_calib_opencv bench/bench_calib_opencv.cpp)
    target_link_libraries(bench_calib_opencv PRIVATE teleaid_core opencv_core opencv_calib3d)
    if(TELEAID_BUILD_TESTS)
      # The tests' 15 views; in the normal suite only where it is built.
      add_test(NAME CalibrationVsOpenCv.SameDetectedPoints COMMAND bench_calib_opencv --views 15)
      set_tests_properties(CalibrationVsOpenCv.SameDetectedPoints PROPERTIES LABELS "calib;opencv" TIMEOUT 600)
    endif()
  else()
    message(STATUS "OpenCV (core, calib3d) not found: bench_calib_opencv not built")
  endif()
endif()
