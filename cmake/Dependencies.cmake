# Every third-party dependency is found here, once (Debian 12 packages; see scripts/install-deps.sh).
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(assimp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d videoio objdetect)
find_package(Ceres REQUIRED)
# The EGL render backend: headless EGL and OpenGL ES 3 (libegl-dev, libgles-dev; Mesa at run time).
find_package(PkgConfig REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)
# The EGL render backend: headless EGL and OpenGL ES 3 (libegl-dev, libgles-dev; Mesa at run time).
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
pkg_check_modules(GLES REQUIRED IMPORTED_TARGET glesv2)

if(EGOEXO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  include(GoogleTest)
endif()
