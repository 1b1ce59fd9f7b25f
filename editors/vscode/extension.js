// The VS Code client of the MARIE language server: starts `marie lsp` over
// stdio when the executable can be found. Highlighting and snippets come from
// the grammar and need no server.
'use strict';

const vscode = require('vscode');
const { LanguageClient, TransportKind } = require('vscode-languageclient/node');
const { resolveServerPath } = require('./server-path');

let client;
let output;

function workspaceDir() {
  const folders = vscode.workspace.workspaceFolders;
  return folders && folders.length > 0 ? folders[0].uri.fsPath : process.cwd();
}

async function startClient() {
  const setting = vscode.workspace.getConfiguration('marie').get('path', 'marie');
  const command = resolveServerPath(setting, process.env, workspaceDir());
  if (!command) {
    output.appendLine(`MARIE language server not started: \`${setting}\` is not an executable ` +
                      'on the PATH. Set `marie.path` to the marie binary to enable it.');
    return;
  }
  const run = { command, args: ['lsp'], transport: TransportKind.stdio };
  const serverOptions = { run, debug: run };
  const clientOptions = {
    documentSelector: [{ scheme: 'file', language: 'marie' },
                       { scheme: 'untitled', language: 'marie' }],
    outputChannel: output,
  };
  client = new LanguageClient('marie', 'MARIE Language Server', serverOptions, clientOptions);
  output.appendLine(`Starting ${command} lsp`);
  try {
    await client.start();
  } catch (error) {
    output.appendLine(`MARIE language server failed to start: ${error.message || error}`);
    client = undefined;
  }
}

async function stopClient() {
  if (!client) return;
  const running = client;
  client = undefined;
  await running.stop();
}

async function restartClient() {
  await stopClient();
  await startClient();
}

async function activate(context) {
  output = vscode.window.createOutputChannel('MARIE');
  context.subscriptions.push(output);
  context.subscriptions.push(vscode.commands.registerCommand('marie.restartServer', restartClient));
  context.subscriptions.push(vscode.workspace.onDidChangeConfiguration((event) => {
    if (event.affectsConfiguration('marie.path')) restartClient();
  }));
  await startClient();
}

function deactivate() {
  return stopClient();
}

module.exports = { activate, deactivate };
