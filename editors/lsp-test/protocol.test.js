// The server's answers to messages that break the protocol, sent as raw bytes.
'use strict';

const { test } = require('node:test');
const assert = require('node:assert/strict');
const { spawn } = require('node:child_process');

const MARIE = process.env.MARIE_BINARY;

function frame(body) {
  return `Content-Length: ${Buffer.byteLength(body)}\r\n\r\n${body}`;
}

// Sends `input` and closes the input; resolves with the messages and the exit status.
function session(input) {
  return new Promise((resolve, reject) => {
    const server = spawn(MARIE, ['lsp'], { stdio: ['pipe', 'pipe', 'ignore'] });
    let output = Buffer.alloc(0);
    const timer = setTimeout(() => { server.kill(); reject(new Error('the server hung')); }, 10000);
    server.stdout.on('data', (chunk) => { output = Buffer.concat([output, chunk]); });
    server.on('exit', (code) => {
      clearTimeout(timer);
      const messages = [];
      let rest = output;
      for (;;) {
        const end = rest.indexOf('\r\n\r\n');
        if (end < 0) break;
        const length = Number(/Content-Length: (\d+)/.exec(rest.subarray(0, end).toString())[1]);
        messages.push(JSON.parse(rest.subarray(end + 4, end + 4 + length).toString()));
        rest = rest.subarray(end + 4 + length);
      }
      resolve({ messages, code });
    });
    server.stdin.end(input);
  });
}

const initialize = frame(JSON.stringify({
  jsonrpc: '2.0', id: 1, method: 'initialize', params: { capabilities: {} },
}));

test('a request before initialize is refused with -32002', async () => {
  const { messages } = await session(frame('{"jsonrpc":"2.0","id":7,"method":"textDocument/hover","params":{}}'));
  assert.equal(messages[0].id, 7);
  assert.equal(messages[0].error.code, -32002);
});

test('malformed messages get parse and invalid-request errors', async () => {
  const { messages } = await session(
    initialize + frame('{not json') + frame('[1,2]') + frame('{"jsonrpc":"2.0","id":2}') +
    'Content-Type: x\r\n\r\n' +
    frame('{"jsonrpc":"2.0","id":3,"method":"no/such"}') +
    frame('{"jsonrpc":"2.0","method":"no/such/notification"}') +
    frame('{"jsonrpc":"2.0","id":4,"method":"shutdown"}') +
    frame('{"jsonrpc":"2.0","id":5,"method":"textDocument/hover","params":{}}'));
  const codes = messages.slice(1).map((m) => (m.error ? m.error.code : 'ok'));
  assert.deepEqual(codes, [-32700, -32600, -32600, -32700, -32601, 'ok', -32600]);
});

test('exit without shutdown ends with status 1, after shutdown with 0', async () => {
  const exit = frame('{"jsonrpc":"2.0","method":"exit"}');
  assert.equal((await session(initialize + exit)).code, 1);
  const shutdown = frame('{"jsonrpc":"2.0","id":2,"method":"shutdown"}');
  assert.equal((await session(initialize + shutdown + exit)).code, 0);
});

test('the end of the input without exit ends the server', async () => {
  const { code, messages } = await session(initialize);
  assert.equal(messages.length, 1);
  assert.equal(code, 1);
});
