// Outputs that are checked: a file written whole appears at once or not at
// all, and standard output reports its write errors (docs/tools.md,
// "Outputs"). Every subcommand writes its files through these.
#pragma once

#include <string>
#include <string_view>

namespace marie {

// Writes `text` as the whole content of `path`. A regular file is written to
// a temporary file in the same folder, given the old file's mode and owner,
// and renamed over it, so that a reader sees the old file or the new one and
// a failure (a full disk, a signal) leaves the old one intact and no
// temporary behind. A symbolic link is written through: the file it points
// to is replaced, the link stays. A file with several hard links, whose
// owner the temporary cannot be given, or in a folder the user may not
// write, is rewritten in place (its old text is put back when the write
// fails); a device or a pipe is written directly.
// A file the user may not write, or that nobody may write (mode without any
// `w`), is refused untouched. False, with `error` saying why, on failure.
bool writeWholeFile(const std::string& path, std::string_view text, std::string& error);

// Whether writeWholeFile(path) is allowed to begin: `path` is a file the user
// may write, or a new name in a folder they may write in. False, with
// `error` saying why not. Lets a long job refuse its output before it starts.
bool canWriteFile(const std::string& path, std::string& error);

// Flushes standard output (std::cout and stdout) and says whether everything
// written to it so far has reached it. False, with `error` saying why.
bool flushStandardOutput(std::string& error);

}  // namespace marie
