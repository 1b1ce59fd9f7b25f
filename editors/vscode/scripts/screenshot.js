// Renders a sample with the MARIE TextMate grammar and the colours of VS Code's
// Dark+ theme to HTML, then photographs it with headless Chromium:
//   node editors/vscode/scripts/screenshot.js [SOURCE] [OUTPUT.png]
// (defaults: editors/samples/hallway.plan, editors/screenshot.png).
'use strict';

const fs = require('fs');
const os = require('os');
const path = require('path');
const { execFileSync } = require('child_process');
const textmate = require('vscode-textmate');
const oniguruma = require('vscode-oniguruma');

const editors = path.resolve(__dirname, '..', '..');
const source = path.resolve(process.argv[2] || path.join(editors, 'samples', 'hallway.plan'));
const output = path.resolve(process.argv[3] || path.join(editors, 'screenshot.png'));

// Dark+ colours by scope prefix; the longest prefix of the innermost scope wins.
const theme = {
  background: '#1e1e1e',
  foreground: '#d4d4d4',
  lineNumber: '#858585',
  rules: {
    comment: '#6a9955',
    string: '#ce9178',
    'constant.character.escape': '#d7ba7d',
    'constant.numeric': '#b5cea8',
    'keyword.other.unit': '#b5cea8',
    'constant.language': '#569cd6',
    keyword: '#569cd6',
    'keyword.control': '#c586c0',
    'keyword.operator': '#d4d4d4',
    'storage.type': '#569cd6',
    'entity.name.function': '#dcdcaa',
    'entity.name.type': '#4ec9b0',
    'support.type': '#4ec9b0',
    'entity.name.label': '#c8c8c8',
    variable: '#9cdcfe',
    'variable.other.enummember': '#4fc1ff',
  },
};

function colourOf(scopes) {
  for (let i = scopes.length - 1; i >= 0; i -= 1) {
    let best;
    for (const selector of Object.keys(theme.rules)) {
      const matches = scopes[i] === selector || scopes[i].startsWith(`${selector}.`);
      if (matches && (!best || selector.length > best.length)) best = selector;
    }
    if (best) return theme.rules[best];
  }
  return theme.foreground;
}

const escapeHtml = (text) =>
  text.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');

async function loadGrammar() {
  const wasm = fs.readFileSync(require.resolve('vscode-oniguruma/release/onig.wasm'));
  await oniguruma.loadWASM(wasm.buffer);
  const registry = new textmate.Registry({
    onigLib: Promise.resolve({
      createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
      createOnigString: (text) => new oniguruma.OnigString(text),
    }),
    loadGrammar: async (scopeName) => {
      if (scopeName !== 'source.marie') return null;
      const file = path.join(editors, 'vscode', 'syntaxes', 'marie.tmLanguage.json');
      return textmate.parseRawGrammar(fs.readFileSync(file, 'utf8'), file);
    },
  });
  return registry.loadGrammar('source.marie');
}

function renderHtml(grammar, text) {
  let state = textmate.INITIAL;
  const rows = text.replace(/\n$/, '').split('\n').map((line, index) => {
    const { tokens, ruleStack } = grammar.tokenizeLine(line, state);
    state = ruleStack;
    const spans = tokens.map((token) => {
      const piece = escapeHtml(line.slice(token.startIndex, token.endIndex));
      return `<span style="color:${colourOf(token.scopes)}">${piece}</span>`;
    }).join('');
    return `<div class="row"><span class="number">${index + 1}</span>${spans || ' '}</div>`;
  });
  return `<!DOCTYPE html>
<html><head><meta charset="utf-8"><style>
  body { margin: 0; background: ${theme.background}; }
  .title { background: #323233; color: #cccccc; font: 13px 'DejaVu Sans', sans-serif;
           padding: 7px 14px; }
  pre { margin: 0; padding: 10px 0; color: ${theme.foreground};
        font: 14px/20px 'DejaVu Sans Mono', monospace; }
  .row { white-space: pre; }
  .number { display: inline-block; width: 3em; padding-right: 1.5em; text-align: right;
            color: ${theme.lineNumber}; }
</style></head><body>
<div class="title">${escapeHtml(path.basename(source))} — MARIE</div>
<pre>${rows.join('')}</pre>
</body></html>
`;
}

function chromium() {
  for (const name of ['chromium', 'chromium-browser', 'google-chrome']) {
    try {
      return execFileSync('sh', ['-c', `command -v ${name}`], { encoding: 'utf8' }).trim();
    } catch {
      // not installed under this name
    }
  }
  throw new Error('headless Chromium is needed: apt-get install chromium');
}

async function main() {
  const text = fs.readFileSync(source, 'utf8');
  const html = renderHtml(await loadGrammar(), text);
  const work = fs.mkdtempSync(path.join(os.tmpdir(), 'marie-screenshot-'));
  const page = path.join(work, 'sample.html');
  fs.writeFileSync(page, html);
  const lines = text.replace(/\n$/, '').split('\n').length;
  const height = 32 + 20 + lines * 20 + 4;
  execFileSync(chromium(), [
    '--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--no-first-run', '--hide-scrollbars',
    `--user-data-dir=${path.join(work, 'profile')}`, `--screenshot=${output}`,
    `--window-size=980,${height}`, `file://${page}`,
  ], { stdio: ['ignore', 'ignore', 'pipe'] });
  fs.rmSync(work, { recursive: true, force: true });
  console.log(`wrote ${output}`);
}

main().catch((error) => {
  console.error(error.message || error);
  process.exit(1);
});
