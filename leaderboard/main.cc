// paw4d-board: leaderboard tables (Markdown, LaTeX, CSV, JSON, HTML) from paw4d-eval results.
// This file only dispatches; the command lives in cmd_board.cc.
#include "cli/cli.h"
#include "leaderboard/commands.h"

int main(int argc, char** argv) {
  return paw4d::RunTool(
      {"paw4d-board", "Leaderboard tables and a static HTML page from paw4d-eval result files.", false}, argc, argv,
      [](CLI::App& app) { paw4d::board::AddBoardCommand(app); });
}
