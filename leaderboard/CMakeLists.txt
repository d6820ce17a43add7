# paw4d::board: result collection, statistics, table and page export; paw4d-board.
# Private: paw4d::formats for reading prediction directories (overlay frames of the HTML page),
# OpenCV imgproc/imgcodecs for the thumbnails.
paw4d_add_library(board SOURCES results.cc stats.cc table.cc export.cc html.cc overlay.cc board.cc
  PUBLIC_DEPS paw4d::core PRIVATE_DEPS paw4d::formats opencv_imgproc opencv_imgcodecs)
paw4d_add_executable(paw4d-board SOURCES main.cc DEPS paw4d::board)
