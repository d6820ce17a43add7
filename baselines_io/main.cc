// paw4d-import: other methods' outputs → prediction directories, external priors → priors
// directories. See docs/importers.md.
#include "baselines_io/commands.h"
#include "cli/cli.h"

int main(int argc, char** argv) {
  return paw4d::RunTool({"paw4d-import", "Imports other methods' outputs and external priors into PAW4D formats."}, argc,
                        argv, [](CLI::App& app) { paw4d::io::AddImportCommands(app); });
}
