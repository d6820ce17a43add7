#include "cli/cli.h"

#include <cstdio>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/format_versions.h"
#include "core/log.h"
#include "core/version.h"

namespace paw4d {

int ReportException(const std::string& tool_name, std::exception_ptr error) {
  try {
    std::rethrow_exception(error);
  } catch (const UsageError& e) {
    fmt::print(stderr, "{}: usage error: {} (see {} --help)\n", tool_name, e.OneLine(), tool_name);
    return 2;
  } catch (const Error& e) {
    fmt::print(stderr, "{}: error: {}\n", tool_name, e.OneLine());
    return 1;
  } catch (const std::bad_alloc&) {
    fmt::print(stderr, "{}: error: out of memory (try fewer threads or a smaller input)\n", tool_name);
    return 1;
  } catch (const std::exception& e) {
    std::string what = e.what();
    for (char& c : what)
      if (c == '\n') c = ' ';
    fmt::print(stderr, "{}: error: {}\n", tool_name, what);
    return 1;
  } catch (...) {
    fmt::print(stderr, "{}: error: unknown exception (a bug: please report it)\n", tool_name);
    return 1;
  }
}

namespace {
int RunParsed(const ToolSpec& spec, CLI::App& app, const std::function<void()>& parse) {
  try {
    parse();
    bool has_subcommands = !app.get_subcommands([](CLI::App*) { return true; }).empty();
    if (spec.requires_subcommand && has_subcommands && app.get_subcommands().empty()) {
      // A tool made of subcommands was called without one.
      fmt::print(stderr, "{}", app.help());
      return 2;
    }
    return 0;
  } catch (const CLI::CallForHelp&) {
    fmt::print("{}", app.help());
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    fmt::print("{}", app.help("", CLI::AppFormatMode::All));
    return 0;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return 0;
    std::string what = e.what();
    for (char& c : what)
      if (c == '\n') c = ' ';
    fmt::print(stderr, "{}: usage error: {} (see {} --help)\n", spec.name, what, spec.name);
    return 2;
  } catch (...) {
    return ReportException(spec.name, std::current_exception());
  }
}

void AddCommonOptions(const ToolSpec& spec, CLI::App& app) {
  app.option_defaults()->always_capture_default();
  app.set_help_all_flag("--help-all", "Print help for every subcommand");
  app.add_flag_callback(
      "--version",
      [&spec]() {
        fmt::print("{}", VersionText(spec.name));
        throw CLI::Success();
      },
      "Print the version, git hash and format versions, then exit");
  app.add_option_function<std::string>(
         "--log-level", [](const std::string& level) { SetLogLevel(ParseLogLevel(level)); },
         "Messages on stderr at this level and above")
      ->check(CLI::IsMember({"debug", "info", "warning", "error", "off"}))
      ->default_str("info");
  app.add_flag_callback(
      "-q,--quiet", []() { SetLogLevel(LogLevel::kWarning); }, "Only warnings and errors on stderr (no progress)");
  app.fallthrough();
}
}  // namespace

CLI::Option* AddListOption(CLI::App* app, const std::string& name, std::vector<std::string>* values,
                           const std::string& description, bool split_commas) {
  CLI::Option* option = app->add_option(name, *values, description)->allow_extra_args(false);
  if (split_commas) option->delimiter(',');
  return option;
}

int RunTool(const ToolSpec& spec, int argc, char** argv, const std::function<void(CLI::App&)>& configure) {
  std::vector<std::string> args;
  for (int i = 1; i < argc; ++i) args.emplace_back(argv[i]);
  return RunTool(spec, args, configure);
}

int RunTool(const ToolSpec& spec, const std::vector<std::string>& args,
            const std::function<void(CLI::App&)>& configure) {
  CLI::App app(spec.description, spec.name);
  try {
    AddCommonOptions(spec, app);
    configure(app);
  } catch (...) {
    return ReportException(spec.name, std::current_exception());
  }
  // CLI11 parses a reversed vector of arguments.
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  return RunParsed(spec, app, [&]() { app.parse(reversed); });
}

}  // namespace paw4d
