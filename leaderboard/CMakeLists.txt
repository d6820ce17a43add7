# paw4d::board: result collection, statistics, table and page export; paw4d-board is main.cc
# plus cmd_board.cc (the command, AddBoardCommand of commands.h).
# paw4d::formats (public: overlay.h shares formats::EvaluationCamera with the evaluator) reads the
# prediction directories of the overlay frames; OpenCV imgproc/imgcodecs for the thumbnails.
paw4d_add_library(board SOURCES results.cc stats.cc table.cc export.cc html.cc overlay.cc board.cc
  PUBLIC_DEPS paw4d::core paw4d::formats PRIVATE_DEPS opencv_imgproc opencv_imgcodecs)
paw4d_add_executable(paw4d-board SOURCES main.cc cmd_board.cc DEPS paw4d::board)
