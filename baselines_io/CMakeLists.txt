# paw4d::io: importers of other methods' outputs (prediction directories) and of external priors
# (priors directories). paw4d-import is main.cc. Private: paw4d::formats (the prediction manifest
# reader and writer).
paw4d_add_library(io
  SOURCES common.cc methods.cc priors.cc commands.cc hunyuan.cc pferd.cc cmd_dataset.cc
  PUBLIC_DEPS paw4d::core paw4d::model
  PRIVATE_DEPS paw4d::formats opencv_imgproc opencv_imgcodecs opencv_videoio opencv_calib3d)
paw4d_add_executable(paw4d-import SOURCES main.cc DEPS paw4d::io)
