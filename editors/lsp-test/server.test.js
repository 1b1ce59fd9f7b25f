// Drives the real `marie lsp` through a whole editing session with the
// protocol library that VS Code's client is built on: initialize, open a file
// with an error, the features, an edit that fixes it, shutdown and exit.
// The binary comes from MARIE_BINARY.
'use strict';

const { test, after } = require('node:test');
const assert = require('node:assert/strict');
const { spawn } = require('node:child_process');
const fs = require('node:fs');
const os = require('node:os');
const path = require('node:path');
const { pathToFileURL } = require('node:url');
const lsp = require('vscode-languageserver-protocol/node');
const { BROKEN, BROKEN_LINE, FIXED_LINE, find } = require('./fixture');

const MARIE = process.env.MARIE_BINARY;
if (!MARIE || !fs.existsSync(MARIE)) {
  throw new Error('set MARIE_BINARY to the marie executable (got ' + JSON.stringify(MARIE) + ')');
}

const folder = fs.mkdtempSync(path.join(os.tmpdir(), 'marie-lsp-'));
// A name with a space and a non-ASCII letter: the URI is percent-encoded.
const planPath = path.join(folder, 'hall way é.plan');
fs.writeFileSync(planPath, BROKEN);
const uri = pathToFileURL(planPath).href;

const server = spawn(MARIE, ['lsp'], { stdio: ['pipe', 'pipe', 'pipe'] });
let stderr = '';
server.stderr.on('data', (chunk) => { stderr += chunk; });
const exited = new Promise((resolve) => server.on('exit', (code) => resolve(code)));

const connection = lsp.createProtocolConnection(
  new lsp.StreamMessageReader(server.stdout), new lsp.StreamMessageWriter(server.stdin));

// Diagnostics arrive as notifications; waiters take them in order.
const published = [];
const waiting = [];
connection.onNotification(lsp.PublishDiagnosticsNotification.type, (params) => {
  if (waiting.length > 0) waiting.shift()(params);
  else published.push(params);
});
function nextDiagnostics() {
  if (published.length > 0) return Promise.resolve(published.shift());
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('no diagnostics within 10 s')), 10000);
    waiting.push((params) => { clearTimeout(timer); resolve(params); });
  });
}
connection.listen();

after(() => {
  connection.dispose();
  if (server.exitCode === null) server.kill();
  fs.rmSync(folder, { recursive: true, force: true });
});

const doc = { uri };
const at = (needle, nth = 0) => ({ textDocument: doc, position: find(BROKEN, needle, nth) });

test('initialize announces the features', async () => {
  const result = await connection.sendRequest(lsp.InitializeRequest.type, {
    processId: process.pid, rootUri: pathToFileURL(folder).href, capabilities: {},
  });
  const caps = result.capabilities;
  assert.equal(caps.hoverProvider, true);
  assert.equal(caps.definitionProvider, true);
  assert.equal(caps.referencesProvider, true);
  assert.equal(caps.documentSymbolProvider, true);
  assert.equal(caps.documentFormattingProvider, true);
  assert.ok(caps.completionProvider);
  assert.equal(caps.textDocumentSync.openClose, true);
  assert.equal(result.serverInfo.name, 'marie');
  await connection.sendNotification(lsp.InitializedNotification.type, {});
});

test('didOpen publishes the error at its UTF-16 range', async () => {
  await connection.sendNotification(lsp.DidOpenTextDocumentNotification.type, {
    textDocument: { uri, languageId: 'marie', version: 1, text: BROKEN },
  });
  const params = await nextDiagnostics();
  assert.equal(params.uri, uri);
  assert.equal(params.version, 1);
  const errors = params.diagnostics.filter((d) => d.severity === lsp.DiagnosticSeverity.Error);
  assert.equal(errors.length, 1, JSON.stringify(params.diagnostics));
  const [error] = errors;
  const start = find(BROKEN, 'pth_found');
  assert.deepEqual(error.range, { start, end: { line: start.line, character: start.character + 9 } });
  // The emoji before it is two UTF-16 units and `ö`, `ß` one each: not the byte column.
  assert.notEqual(start.character, Buffer.byteLength(BROKEN_LINE.slice(0, start.character)));
  assert.equal(error.source, 'marie');
  assert.match(String(error.code), /^E\d{4}$/);
  assert.match(error.message, /pth_found/);
  assert.ok(Array.isArray(error.relatedInformation) && error.relatedInformation.length > 0,
            'the fix-it suggestion comes as related information');
  assert.equal(error.relatedInformation[0].location.uri, uri);
});

test('codeAction offers the fix-it as a quick fix', async () => {
  const start = find(BROKEN, 'pth_found');
  const range = { start, end: { line: start.line, character: start.character + 9 } };
  const actions = await connection.sendRequest(lsp.CodeActionRequest.type, {
    textDocument: doc, range, context: { diagnostics: [] },
  });
  assert.equal(actions.length, 1);
  assert.equal(actions[0].kind, 'quickfix');
  assert.deepEqual(actions[0].edit.changes[uri], [{ range, newText: 'path_found' }]);
});

test('hover on a flag tells its kind, initial value and the nodes that turn it on', async () => {
  const hover = await connection.sendRequest(lsp.HoverRequest.type, at('path_found', 0));
  const text = hover.contents.value;
  assert.match(text, /plan flag, initially `false`/);
  assert.match(text, /turned on by: .*`replan\/plan_path`/);
  assert.match(text, /`hallway\/plan_path`/);
});

test('hover on an operation shows its signature with defaults', async () => {
  const hover = await connection.sendRequest(lsp.HoverRequest.type, at('drive_path()'));
  assert.match(hover.contents.value, /operation drive_path\(speed: speed = 0\.4 m\/s\);/);
});

test('hover on a macro shows its preconditions and what it achieves', async () => {
  const hover = await connection.sendRequest(lsp.HoverRequest.type, at('replan'));
  assert.match(hover.contents.value, /preconditions: initial `!path_found`, during none/);
  assert.match(hover.contents.value, /achieves \(final\): `path_found`/);
});

test('definition of a flag use goes to its declaration', async () => {
  const location = await connection.sendRequest(lsp.DefinitionRequest.type,
                                                at('path_found', 3));
  assert.equal(location.uri, uri);
  const declared = find(BROKEN, 'path_found', 0);
  assert.deepEqual(location.range.start, declared);
});

test('definition of an enum value in an argument goes to the enum', async () => {
  const location = await connection.sendRequest(lsp.DefinitionRequest.type, at('p2)'));
  assert.deepEqual(location.range.start, find(BROKEN, 'p2 }'));
});

test('references of a flag list every use', async () => {
  const locations = await connection.sendRequest(lsp.ReferencesRequest.type, {
    ...at('path_found', 0), context: { includeDeclaration: true },
  });
  const expected = BROKEN.split('path_found').length - 1;
  assert.equal(locations.length, expected);
  assert.ok(locations.every((l) => l.uri === uri));
  const withoutDeclaration = await connection.sendRequest(lsp.ReferencesRequest.type, {
    ...at('path_found', 0), context: { includeDeclaration: false },
  });
  assert.equal(withoutDeclaration.length, expected - 1);
});

test('completion offers flags in a turn list and parameters in a call', async () => {
  const turn = find(BROKEN, 'pth_found');
  const flags = await connection.sendRequest(lsp.CompletionRequest.type,
                                             { textDocument: doc, position: turn });
  const labels = flags.items.map((i) => i.label);
  assert.ok(labels.includes('path_found') && labels.includes('at_end'), labels.join());
  assert.ok(!labels.includes('obstacle'), 'a sensor flag cannot be turned on');

  const call = find(BROKEN, 'target: p2');
  const parameters = await connection.sendRequest(lsp.CompletionRequest.type,
                                                  { textDocument: doc, position: call });
  assert.deepEqual(parameters.items.map((i) => i.label), ['target']);

  const value = find(BROKEN, 'p2)');
  const values = await connection.sendRequest(lsp.CompletionRequest.type,
                                              { textDocument: doc, position: value });
  assert.deepEqual(values.items.map((i) => i.label), ['hall', 'p2']);
});

test('documentSymbol outlines declarations and the plan tree', async () => {
  const symbols = await connection.sendRequest(lsp.DocumentSymbolRequest.type, { textDocument: doc });
  const names = symbols.map((s) => s.name);
  assert.deepEqual(names, ['flags', 'sensors', 'place', 'plan_path', 'drive_path', 'say',
                           'replan', 'hallway']);
  const mission = symbols[symbols.length - 1];
  assert.deepEqual(mission.children.map((c) => c.name), ['say', 'plan_path', 'drive_path']);
  assert.match(mission.children[1].detail, /hallway\/plan_path/);
});

test('formatting returns one edit with the canonical text', async () => {
  const edits = await connection.sendRequest(lsp.DocumentFormattingRequest.type, {
    textDocument: doc, options: { tabSize: 2, insertSpaces: true },
  });
  assert.equal(edits.length, 1);
  assert.deepEqual(edits[0].range.start, { line: 0, character: 0 });
  assert.match(edits[0].newText, /^flags \{ localized = true, path_found, at_end \}$/m);
  assert.match(edits[0].newText, /^sensors \{ obstacle \}$/m);
});

test('didChange that fixes the error clears the diagnostics', async () => {
  const start = find(BROKEN, 'pth_found');
  await connection.sendNotification(lsp.DidChangeTextDocumentNotification.type, {
    textDocument: { uri, version: 2 },
    contentChanges: [{
      range: { start, end: { line: start.line, character: start.character + 3 } },
      text: 'path',
    }],
  });
  const params = await nextDiagnostics();
  assert.equal(params.version, 2);
  assert.deepEqual(params.diagnostics.filter((d) => d.severity === 1), []);
  // The edited text is what the server now sees.
  const hover = await connection.sendRequest(lsp.HoverRequest.type, {
    textDocument: doc, position: find(BROKEN.replace(BROKEN_LINE, FIXED_LINE), 'path_found', 3),
  });
  assert.match(hover.contents.value, /plan flag/);
});

// A world beside the plan, of the same name: checked against it, and given its names.
const worldUri = pathToFileURL(path.join(folder, 'hall way é.world')).href;
const WORLD = [
  'world hall {',
  '  init: obstacle = false;',
  '  drive_pth -> ok after 2 s;',
  '  plan_path(target: p2) -> fail, ok;',
  '}',
  '',
].join('\n');

// The next diagnostics published for `target`; every open document is re-checked on a change.
async function diagnosticsOf(target) {
  for (;;) {
    const params = await nextDiagnostics();
    if (params.uri === target) return params;
  }
}

test('a world is checked against the plan of its name', async () => {
  await connection.sendNotification(lsp.DidOpenTextDocumentNotification.type, {
    textDocument: { uri: worldUri, languageId: 'marie', version: 1, text: WORLD },
  });
  const params = await diagnosticsOf(worldUri);
  assert.deepEqual(params.diagnostics.map((d) => d.code), ['E0701'], JSON.stringify(params));
  const [error] = params.diagnostics;
  assert.equal(error.severity, lsp.DiagnosticSeverity.Error);
  assert.deepEqual(error.range.start, find(WORLD, 'drive_pth'));
  assert.match(error.message, /`drive_pth`, which the plan does not declare/);
});

test('completion in a world offers the plan\'s operations, sensor flags and enum values', async () => {
  const complete = async (needle) => {
    const list = await connection.sendRequest(lsp.CompletionRequest.type, {
      textDocument: { uri: worldUri }, position: find(WORLD, needle),
    });
    return list.items.map((i) => i.label);
  };
  const start = await complete('plan_path(');
  for (const name of ['init', 'at', 'on', 'plan_path', 'drive_path', 'say']) {
    assert.ok(start.includes(name), `${name} in ${start.join()}`);
  }
  assert.ok(!start.includes('path_found'), 'a plan flag is no statement');
  assert.deepEqual(await complete('obstacle'), ['obstacle']);
  assert.deepEqual(await complete('p2)'), ['hall', 'p2']);
});

// Syntax errors in three declarations and type errors in two others: all five
// at once, each at its place (the golden tests/diagnostics/recovery/five_errors).
test('every syntax error at once, and the declarations that parsed still checked', async () => {
  const source = path.join(__dirname, '..', '..', 'tests', 'diagnostics', 'recovery',
    'five_errors.plan');
  const text = fs.readFileSync(source, 'utf8');
  const fiveUri = pathToFileURL(path.join(folder, 'five_errors.plan')).href;
  await connection.sendNotification(lsp.DidOpenTextDocumentNotification.type, {
    textDocument: { uri: fiveUri, languageId: 'marie', version: 1, text },
  });
  const params = await diagnosticsOf(fiveUri);
  const errors = params.diagnostics.filter((d) => d.severity === lsp.DiagnosticSeverity.Error);
  assert.deepEqual(errors.map((d) => [d.range.start.line + 1, d.code]),
    [[7, 'E0101'], [14, 'E0101'], [21, 'E0403'], [27, 'E0101'], [34, 'E0404']],
    JSON.stringify(params));
  assert.deepEqual(errors[1].range.start, find(text, ' charged; }'));
});

test('shutdown then exit ends the server with status 0', async () => {
  const result = await connection.sendRequest(lsp.ShutdownRequest.type);
  assert.equal(result, null);
  await connection.sendNotification(lsp.ExitNotification.type);
  assert.equal(await exited, 0, stderr);
});
