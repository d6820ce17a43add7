#include "core/errors.h"

#include <cstring>

namespace paw4d {

Error::Error(std::string file, std::string problem, std::string hint)
    : std::runtime_error(file.empty() ? problem : file + ": " + problem),
      file_(std::move(file)),
      problem_(std::move(problem)),
      hint_(std::move(hint)) {}

std::string Error::OneLine() const {
  std::string line = file_.empty() ? problem_ : file_ + ": " + problem_;
  if (!hint_.empty()) line += " (" + hint_ + ")";
  for (char& c : line)
    if (c == '\n' || c == '\r') c = ' ';
  return line;
}

std::string SourceLocation(const char* file, int line) {
  std::filesystem::path p(file);
  std::string shown = p.filename().string();
  if (p.has_parent_path()) shown = p.parent_path().filename().string() + "/" + shown;
  return fmt::format("{}:{}", shown, line);
}

}  // namespace paw4d
