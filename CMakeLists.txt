cmake_minimum_required(VERSION 3.25)
project(teleaid VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(TELEAID_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TELEAID_TSAN "Build with ThreadSanitizer" OFF)
option(TELEAID_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TELEAID_BUILD_BENCH "Build the Google Benchmark programs" ON)
set(TELEAID_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "The shared/ folder beside the checkout (eval-sample/ for the cross-check test)")

add_compile_options(-Wall -Wextra -Wpedantic)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 false positives inside libstdc++'s std::string/vector at -O3 (GCC PR 105329, 105651).
  add_compile_options(-Wno-restrict -Wno-stringop-overread)
endif()
if(TELEAID_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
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

# The vision core and everything under the device layer: pure code, no device headers.
add_library(teleaid_core STATIC
  "${CMAKE_CURRENT_BINARY_DIR}/generated/default_config_text.cpp"
  src/image/pgm.cpp
  src/image/y4m.cpp
  src/image/png_writer.cpp
  src/geometry/camera_model.cpp
  src/geometry/transform.cpp
  src/geometry/pose_error.cpp
  src/config/config.cpp
  src/vision/threshold.cpp
  src/vision/connected_components.cpp
  src/vision/ellipse_fit.cpp
  src/vision/ccc.cpp
  src/vision/target.cpp
  src/vision/planar_pose.cpp
  src/vision/windowed_search.cpp
  src/vision/detector.cpp
  src/sim/renderer.cpp
  src/sim/scene_sampler.cpp
  src/image/draw.cpp
)
target_include_directories(teleaid_core PUBLIC include)
target_link_libraries(teleaid_core PUBLIC Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus PNG::PNG)
target_compile_definitions(teleaid_core PUBLIC EIGEN_MPL2_ONLY)

add_executable(teleaid
  src/app/main.cpp
  src/app/cmd_detect.cpp
  src/app/cmd_render.cpp
  src/app/cmd_evaluate.cpp
  src/app/cmd_demo.cpp
  src/app/json.cpp
)
target_include_directories(teleaid PRIVATE src/app)
target_link_libraries(teleaid PRIVATE teleaid_core)
install(TARGETS teleaid RUNTIME DESTINATION bin)
install(FILES firmware-config/teleaid.toml DESTINATION /etc/teleaid)

if(TELEAID_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB TELEAID_TEST_SOURCES CONFIGURE_DEPENDS tests/test_*.cpp)
  add_executable(teleaid_tests ${TELEAID_TEST_SOURCES})
  target_link_libraries(teleaid_tests PRIVATE teleaid_core PNG::PNG GTest::gtest GTest::gtest_main)
  target_compile_definitions(teleaid_tests PRIVATE
    TELEAID_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    TELEAID_SHARED_DIR="${TELEAID_SHARED_DIR}"
    TELEAID_BINARY="$<TARGET_FILE:teleaid>")
  add_dependencies(teleaid_tests teleaid)
  include(GoogleTest)
  gtest_discover_tests(teleaid_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()

if(TELEAID_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_executable(bench_vision bench/bench_vision.cpp)
    target_link_libraries(bench_vision PRIVATE teleaid_core benchmark::benchmark)
  else()
    message(STATUS "Google Benchmark not found: bench/ not built")
  endif()
endif()
