#pragma once
// The command of paw4d-board, defined in cmd_board.cc and compiled only into the executable (the
// library, leaderboard/board.h, has no CLI).
#include <CLI/CLI.hpp>

namespace paw4d::board {

void AddBoardCommand(CLI::App& app);  // paw4d-board RESULTS... --out DIR (cmd_board.cc)

}  // namespace paw4d::board
