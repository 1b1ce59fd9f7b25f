// Finds the `marie` executable that the extension starts as `marie lsp`.
// Kept free of the `vscode` module so that it can be tested with plain Node.
'use strict';

const fs = require('fs');
const path = require('path');

function isExecutableFile(candidate) {
  try {
    if (!fs.statSync(candidate).isFile()) return false;
    fs.accessSync(candidate, fs.constants.X_OK);
    return true;
  } catch {
    return false;
  }
}

// Returns the absolute path of `setting` (a command name looked up on the PATH,
// or a path, relative ones taken from `baseDir`), or undefined when there is
// no such executable.
function resolveServerPath(setting, env = process.env, baseDir = process.cwd(),
                           platform = process.platform) {
  const command = (setting || '').trim() || 'marie';
  const extensions = platform === 'win32'
    ? ['', ...(env.PATHEXT || '.EXE;.CMD;.BAT').split(';').filter(Boolean)]
    : [''];
  const candidatesOf = (stem) => extensions.map((ext) => stem + ext);

  if (command.includes('/') || (platform === 'win32' && command.includes('\\'))) {
    const absolute = path.resolve(baseDir, command);
    return candidatesOf(absolute).find(isExecutableFile);
  }
  const searchPath = env.PATH || env.Path || '';
  for (const dir of searchPath.split(path.delimiter)) {
    if (!dir) continue;
    const found = candidatesOf(path.join(dir, command)).find(isExecutableFile);
    if (found) return found;
  }
  return undefined;
}

module.exports = { resolveServerPath };
