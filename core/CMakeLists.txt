fusemap_library(core
  SOURCES src/error.cpp src/so3.cpp src/se3.cpp src/information_projection.cpp
  DEPS fusemap_blas Eigen3::Eigen)
