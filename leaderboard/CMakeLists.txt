# paw4d::board: result collection, statistics, table and page export; paw4d-board.
paw4d_add_library(board SOURCES results.cc stats.cc table.cc export.cc html.cc board.cc PUBLIC_DEPS paw4d::core)
paw4d_add_executable(paw4d-board SOURCES main.cc DEPS paw4d::board)
