// Checks that the extension's manifest, grammar, language configuration and
// snippets fit together: files exist, ids match, every grammar rule compiles.
'use strict';

const assert = require('assert');
const fs = require('fs');
const path = require('path');
const oniguruma = require('vscode-oniguruma');
const { check, run } = require('./harness');

const root = path.join(__dirname, '..');
const readJson = (file) => JSON.parse(fs.readFileSync(path.join(root, file), 'utf8'));
const manifest = readJson('package.json');
const { contributes } = manifest;

check('one language `marie` for .plan, .macro and .world', () => {
  assert.deepStrictEqual(contributes.languages.map((l) => l.id), ['marie']);
  assert.deepStrictEqual(contributes.languages[0].extensions, ['.plan', '.macro', '.world']);
});

check('the grammar is registered under its own scope name', () => {
  const [entry] = contributes.grammars;
  const grammar = readJson(entry.path);
  assert.strictEqual(entry.language, 'marie');
  assert.strictEqual(grammar.scopeName, entry.scopeName);
});

function* rules(node) {
  if (Array.isArray(node)) {
    for (const item of node) yield* rules(item);
  } else if (node && typeof node === 'object') {
    yield node;
    for (const value of Object.values(node)) yield* rules(value);
  }
}

check('every include of the grammar names a rule of its repository', () => {
  const grammar = readJson(contributes.grammars[0].path);
  const missing = [...rules(grammar)]
    .filter((rule) => typeof rule.include === 'string' && rule.include.startsWith('#'))
    .map((rule) => rule.include.slice(1))
    .filter((name) => !(name in grammar.repository));
  assert.deepStrictEqual(missing, []);
});

check('every pattern of the grammar compiles with Oniguruma', async () => {
  const wasm = fs.readFileSync(require.resolve('vscode-oniguruma/release/onig.wasm'));
  await oniguruma.loadWASM(wasm.buffer);
  const grammar = readJson(contributes.grammars[0].path);
  const broken = [];
  for (const rule of rules(grammar)) {
    for (const key of ['match', 'begin', 'end']) {
      if (typeof rule[key] !== 'string') continue;
      try {
        new oniguruma.OnigScanner([rule[key]]).dispose();
      } catch (error) {
        broken.push(`${rule[key]}: ${error.message}`);
      }
    }
  }
  assert.deepStrictEqual(broken, []);
});

check('the language configuration knows the comments and brackets', () => {
  const config = readJson(contributes.languages[0].configuration);
  assert.strictEqual(config.comments.lineComment, '//');
  assert.deepStrictEqual(config.comments.blockComment, ['/*', '*/']);
  assert.deepStrictEqual(config.brackets, [['{', '}'], ['(', ')']]);
  const increase = new RegExp(config.indentationRules.increaseIndentPattern);
  const decrease = new RegExp(config.indentationRules.decreaseIndentPattern);
  assert.ok(increase.test('  and go {'));
  assert.ok(increase.test('operation go(to: place,'));
  assert.ok(!increase.test('  simple go() { turn_on: a; }'));
  assert.ok(!increase.test('  // a comment {'));
  assert.ok(decrease.test('  }'));
  assert.ok(!decrease.test('  simple go();'));
  assert.ok(new RegExp(config.folding.markers.start).test('  // #region drive'));
});

check('a snippet for each node kind and for mission, macro and world', () => {
  const snippets = readJson(contributes.snippets[0].path);
  for (const kind of ['and', 'or', 'action', 'simple', 'elementary', 'mission', 'macro', 'world']) {
    const snippet = snippets[kind];
    assert.ok(snippet, `no snippet for ${kind}`);
    assert.strictEqual(snippet.prefix, kind);
    assert.ok(snippet.body[0].startsWith(`${kind} `), `${kind} snippet starts with ${snippet.body[0]}`);
  }
});

check('the settings: marie.path defaults to marie on the PATH', () => {
  const properties = contributes.configuration.properties;
  assert.strictEqual(properties['marie.path'].default, 'marie');
  assert.ok(fs.existsSync(path.join(root, manifest.main)));
});

run();
