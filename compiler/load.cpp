// Loading: the root file, its imports depth first (each canonical path once,
// cycles reported at the import that closes them), then the --library files;
// and what each kind of file may hold.
#include <algorithm>
#include <filesystem>
#include <optional>
#include <system_error>

#include <fmt/format.h>

#include <marie/data.hpp>

#include "compiler/passes.hpp"
#include "diagnostics/file_read.hpp"
#include "grammar/parse.hpp"

namespace marie::compiler {
namespace fs = std::filesystem;

std::string defaultStdlibDir() {
  const std::string data = dataDirectory();
  return data.empty() ? std::string() : data + "/stdlib_macros";
}

namespace {

std::string canonicalKey(const fs::path& path) {
  std::error_code error;
  fs::path canonical = fs::weakly_canonical(fs::absolute(path, error), error);
  return (error ? path.lexically_normal() : canonical).string();
}

enum class Found : std::uint8_t { File, Directory, Nothing };

class Loader {
 public:
  Loader(const CompileOptions& options, Compilation& compilation)
      : options_(options), compilation_(compilation) {}

  void loadTop(const std::string& path, bool isLibrary) {
    fs::path given(path);
    Found found = probe(given);
    if (found == Found::Nothing && !options_.overlays.count(path)) {
      compilation_.diagnostics.cannot_read_file(Span{}, path, "no such file");
      ok_ = false;
      return;
    }
    if (found == Found::Directory) {
      compilation_.diagnostics.cannot_read_file(Span{}, path, "it is a directory");
      ok_ = false;
      return;
    }
    load(given, path, Span{}, isLibrary, /*isRoot=*/!isLibrary);
  }

  bool ok() const { return ok_; }
  // The errors the parser reported and recovered from, which do not stop the checks.
  std::size_t recoveredErrors() const { return recoveredErrors_; }
  const std::vector<LoadedFile>& order() const { return order_; }
  const std::vector<std::size_t>& orderIndexes() const { return orderIndexes_; }

 private:
  struct Visit {
    bool done = false;
  };

  Found probe(const fs::path& path) const {
    if (options_.overlays.count(path.string()) || options_.overlays.count(canonicalKey(path)))
      return Found::File;
    std::error_code error;
    fs::file_status status = fs::status(path, error);
    if (error || !fs::exists(status)) return Found::Nothing;
    return fs::is_directory(status) ? Found::Directory : Found::File;
  }

  // The text of `path`: its overlay, or the file if it is a regular file
  // within the limit (a device or a pipe such as `/dev/zero` could be read
  // forever). Nullopt with `why` when it cannot be read; over the limit,
  // `largeSize` is set to the file's size as far as it was read.
  std::optional<std::string> read(const fs::path& path, std::string& why,
                                  std::uintmax_t& largeSize) const {
    auto overlay = options_.overlays.find(path.string());
    if (overlay == options_.overlays.end()) overlay = options_.overlays.find(canonicalKey(path));
    if (overlay != options_.overlays.end()) {
      if (overlay->second.size() > grammar::kMaxSourceBytes) largeSize = overlay->second.size();
      return overlay->second;
    }
    FileRead file = readBoundedFile(path.string(), grammar::kMaxSourceBytes);
    if (file.status == FileRead::Status::TooLarge) largeSize = file.size;
    if (!file.ok()) {
      why = file.why(grammar::kMaxSourceBytes);
      return std::nullopt;
    }
    return std::move(file.text);
  }

  // Loads `path` (shown as `display`), then its imports. `from` is the import
  // string that named it, for errors.
  void load(const fs::path& path, const std::string& display, Span from, bool isLibrary,
            bool isRoot) {
    std::string key = canonicalKey(path);
    if (auto seen = visits_.find(key); seen != visits_.end()) {
      if (!seen->second.done) reportCycle(key, display, from);
      return;  // an identical re-import: loaded once
    }
    std::string why;
    std::uintmax_t largeSize = 0;
    std::optional<std::string> text = read(path, why, largeSize);
    if (largeSize != 0) {
      // Keep the first line for the diagnostic's snippet, so that it has a place.
      if (!from.valid()) {
        std::string firstLine;
        if (text) firstLine = text->substr(0, std::min<std::size_t>(text->find('\n'), 200));
        FileId id = compilation_.sources.add(display, std::move(firstLine));
        from = Span{id, 0, 0};
      }
      compilation_.diagnostics.file_too_large(from, display, largeSize, grammar::kMaxSourceBytes);
      ok_ = false;
      return;
    }
    if (!text) {
      compilation_.diagnostics.cannot_read_file(from, display, why);
      ok_ = false;
      return;
    }
    visits_[key] = Visit{};
    stack_.push_back({key, display});

    Diagnostics& diags = compilation_.diagnostics;
    FileId id = compilation_.sources.add(display, std::move(*text));
    std::size_t errorsBefore = diags.errorCount();
    std::size_t index = compilation_.files.size();
    compilation_.files.push_back(grammar::parse(compilation_.sources, id, diags));
    compilation_.files.back().file = id;
    bool parsed = diags.errorCount() == errorsBefore;
    // The parser recovers from its errors, so the declarations that parsed are
    // still checked; not those of a file it refused or stopped reading.
    if (compilation_.files.back().complete) {
      recoveredErrors_ += diags.errorCount() - errorsBefore;
    } else {
      ok_ = false;
    }

    LoadedFile loaded;
    loaded.isRoot = isRoot;
    loaded.isLibrary = isLibrary;
    std::string extension = path.extension().string();
    loaded.isWorld = extension == ".world";
    loaded.isPlan = isRoot && extension == ".plan";
    checkFileKind(compilation_.files[index], loaded, extension, display, parsed);

    // Copy the imports out: loading them grows compilation_.files.
    std::vector<ast::Import> imports;
    for (const ast::Declaration& d : compilation_.files[index].declarations) {
      if (auto* import = std::get_if<ast::Import>(&d)) imports.push_back(*import);
    }
    for (const ast::Import& import : imports) loadImport(path, import, isLibrary);

    stack_.pop_back();
    visits_[key].done = true;
    order_.push_back(loaded);
    orderIndexes_.push_back(index);
  }

  void loadImport(const fs::path& importer, const ast::Import& import, bool isLibrary) {
    std::vector<fs::path> folders;
    fs::path target(import.path);
    std::vector<fs::path> candidates;
    if (target.is_absolute()) {
      candidates.push_back(target);
    } else {
      folders.push_back(importer.parent_path());
      for (const std::string& dir : options_.includeDirs) folders.emplace_back(dir);
      folders.emplace_back(options_.stdlibDir.empty() ? defaultStdlibDir() : options_.stdlibDir);
      for (const fs::path& folder : folders)
        candidates.push_back((folder / target).lexically_normal());
    }
    bool sawDirectory = false;
    for (const fs::path& candidate : candidates) {
      Found found = probe(candidate);
      if (found == Found::File) {
        load(candidate, candidate.generic_string(), import.pathSpan, isLibrary, false);
        return;
      }
      sawDirectory = sawDirectory || found == Found::Directory;
    }
    ok_ = false;
    if (sawDirectory) {
      compilation_.diagnostics.import_not_a_file(import.pathSpan, import.path);
      return;
    }
    std::string searched;
    for (const fs::path& folder : folders) {
      if (!searched.empty()) searched += ", ";
      searched += fmt::format("`{}`", folder.empty() ? std::string(".") : folder.generic_string());
    }
    Diagnostic& d = compilation_.diagnostics.import_not_found(import.pathSpan, import.path);
    if (!searched.empty()) d.note(Span{}, "searched in " + searched);
  }

  void reportCycle(const std::string& key, const std::string& display, Span from) {
    std::string cycle;
    bool inCycle = false;
    for (const auto& [openKey, openDisplay] : stack_) {
      inCycle = inCycle || openKey == key;
      if (inCycle) cycle += openDisplay + " -> ";
    }
    cycle += display;
    compilation_.diagnostics.import_cycle(from, cycle);
    ok_ = false;
  }

  // What each kind of file may hold: a `.plan` root exactly one mission, any
  // other file none; a `world` only in a `.world` file, which holds nothing else.
  void checkFileKind(const ast::File& file, const LoadedFile& loaded, const std::string& extension,
                     const std::string& display, bool parsed) {
    Diagnostics& diags = compilation_.diagnostics;
    if (loaded.isWorld) {
      worldOfFile(file, parsed, diags);
      return;
    }
    int missions = 0;
    for (const ast::Declaration& d : file.declarations) {
      if (auto* world = std::get_if<ast::World>(&d)) {
        diags.world_misplaced(world->keyword);
        continue;
      }
      auto* tree = std::get_if<ast::Tree>(&d);
      if (!tree || !tree->isMission) continue;
      if (loaded.isPlan) {
        if (++missions > 1) diags.mission_twice(tree->keyword);
      } else if (!loaded.isRoot) {
        diags.mission_in_import(tree->keyword, display);
      } else {
        diags.mission_in_library(tree->keyword, extension.empty() ? display : extension);
      }
    }
    // After a syntax error the mission may be in the part that did not parse.
    Span fileStart{file.file, 0, 0};
    if (parsed && loaded.isPlan && missions == 0) diags.mission_missing(fileStart);
  }

  const CompileOptions& options_;
  Compilation& compilation_;
  bool ok_ = true;
  std::size_t recoveredErrors_ = 0;
  std::unordered_map<std::string, Visit> visits_;
  std::vector<std::pair<std::string, std::string>> stack_;  // canonical key, shown path
  std::vector<LoadedFile> order_;                           // post-order: library order
  std::vector<std::size_t> orderIndexes_;                   // into compilation_.files
};

}  // namespace

std::optional<FileId> readWorldFile(const std::string& path, const CompileOptions& options,
                                    SourceManager& sources, Diagnostics& diags) {
  std::string contents;
  if (auto overlay = options.overlays.find(path); overlay != options.overlays.end()) {
    contents = overlay->second;
  } else {
    FileRead file = readBoundedFile(path, grammar::kMaxSourceBytes);
    if (file.status == FileRead::Status::TooLarge) {
      diags.file_too_large(Span{}, path, file.size, grammar::kMaxSourceBytes);
      return std::nullopt;
    }
    if (!file.ok()) {
      diags.cannot_read_file(Span{}, path, file.why(grammar::kMaxSourceBytes));
      return std::nullopt;
    }
    contents = std::move(file.text);
  }
  if (contents.size() > grammar::kMaxSourceBytes) {
    diags.file_too_large(Span{}, path, contents.size(), grammar::kMaxSourceBytes);
    return std::nullopt;
  }
  return sources.add(path, std::move(contents));
}

bool loadProgram(const std::string& rootPath, const CompileOptions& options,
                 Compilation& compilation, Model& model) {
  Loader loader(options, compilation);
  loader.loadTop(rootPath, /*isLibrary=*/false);
  for (const std::string& library : options.libraryFiles) loader.loadTop(library, true);
  // compilation.files is complete now, so pointers into it stay valid.
  model.files = loader.order();
  for (std::size_t i = 0; i < model.files.size(); ++i) {
    model.files[i].ast = &compilation.files[loader.orderIndexes()[i]];
    if (model.files[i].isRoot) model.root = model.files[i].ast;
  }
  return loader.ok() && compilation.diagnostics.errorCount() == loader.recoveredErrors();
}

}  // namespace marie::compiler
