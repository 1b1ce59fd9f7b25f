// Checks the language-server client without VS Code: `vscode` and
// `vscode-languageclient/node` are replaced by recording stand-ins.
'use strict';

const assert = require('assert');
const fs = require('fs');
const os = require('os');
const path = require('path');
const Module = require('module');
const { check, run } = require('./harness');

const events = [];
let settings = {};
let configurationListener;

const fakeVscode = {
  workspace: {
    workspaceFolders: undefined,
    getConfiguration: () => ({ get: (key, fallback) => (key in settings ? settings[key] : fallback) }),
    onDidChangeConfiguration: (listener) => {
      configurationListener = listener;
      return { dispose() {} };
    },
  },
  window: {
    createOutputChannel: () => ({ appendLine: (line) => events.push(['log', line]), dispose() {} }),
  },
  commands: { registerCommand: (name) => { events.push(['command', name]); return { dispose() {} }; } },
};

class FakeLanguageClient {
  constructor(id, name, serverOptions, clientOptions) {
    this.id = id;
    this.serverOptions = serverOptions;
    this.clientOptions = clientOptions;
    events.push(['client', this]);
  }
  async start() { events.push(['start', this]); }
  async stop() { events.push(['stop', this]); }
}

const originalLoad = Module._load;
Module._load = function load(request, ...rest) {
  if (request === 'vscode') return fakeVscode;
  if (request === 'vscode-languageclient/node') {
    return { LanguageClient: FakeLanguageClient, TransportKind: { stdio: 0 } };
  }
  return originalLoad.call(this, request, ...rest);
};

const extension = require('../extension');
const { resolveServerPath } = require('../server-path');

function tempDirWith(files) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'marie-client-'));
  for (const [name, mode] of Object.entries(files)) {
    fs.writeFileSync(path.join(dir, name), '#!/bin/sh\nexit 0\n');
    fs.chmodSync(path.join(dir, name), mode);
  }
  return dir;
}

const binDir = tempDirWith({ marie: 0o755, 'marie-text': 0o644 });
const emptyDir = tempDirWith({});

function context() {
  return { subscriptions: [] };
}

check('the server is looked up on the PATH', () => {
  assert.strictEqual(resolveServerPath('marie', { PATH: `${emptyDir}:${binDir}` }),
                     path.join(binDir, 'marie'));
});

check('a file that is not executable is not a server', () => {
  assert.strictEqual(resolveServerPath('marie-text', { PATH: binDir }), undefined);
  assert.strictEqual(resolveServerPath('marie', { PATH: emptyDir }), undefined);
});

check('marie.path may be a path, relative to the workspace', () => {
  assert.strictEqual(resolveServerPath('./marie', { PATH: '' }, binDir), path.join(binDir, 'marie'));
  assert.strictEqual(resolveServerPath(path.join(binDir, 'marie'), { PATH: '' }),
                     path.join(binDir, 'marie'));
  assert.strictEqual(resolveServerPath('./missing', { PATH: '' }, binDir), undefined);
});

check('an empty marie.path means marie on the PATH', () => {
  assert.strictEqual(resolveServerPath('  ', { PATH: binDir }), path.join(binDir, 'marie'));
});

check('activation starts `marie lsp` over stdio for marie documents', async () => {
  events.length = 0;
  settings = { path: path.join(binDir, 'marie') };
  await extension.activate(context());
  const clients = events.filter(([kind]) => kind === 'client').map(([, client]) => client);
  assert.strictEqual(clients.length, 1);
  const { run: runOptions } = clients[0].serverOptions;
  assert.deepStrictEqual([runOptions.command, runOptions.args, runOptions.transport],
                         [path.join(binDir, 'marie'), ['lsp'], 0]);
  assert.ok(clients[0].clientOptions.documentSelector.some((s) => s.language === 'marie'));
  assert.ok(events.some(([kind, client]) => kind === 'start' && client === clients[0]));
  assert.ok(events.some(([kind, name]) => kind === 'command' && name === 'marie.restartServer'));
  await extension.deactivate();
});

check('without the executable no server starts and the log says how to set marie.path',
      async () => {
        events.length = 0;
        settings = { path: path.join(emptyDir, 'marie') };
        await extension.activate(context());
        assert.strictEqual(events.filter(([kind]) => kind === 'client').length, 0);
        assert.ok(events.some(([kind, line]) => kind === 'log' && line.includes('marie.path')));
        await extension.deactivate();
      });

check('changing marie.path restarts the server', async () => {
  events.length = 0;
  settings = { path: path.join(binDir, 'marie') };
  await extension.activate(context());
  await configurationListener({ affectsConfiguration: (key) => key === 'marie.path' });
  await new Promise((resolve) => setImmediate(resolve));
  const kinds = events.map(([kind]) => kind).filter((kind) => kind !== 'log' && kind !== 'command');
  assert.deepStrictEqual(kinds, ['client', 'start', 'stop', 'client', 'start']);
  await extension.deactivate();
});

run();
