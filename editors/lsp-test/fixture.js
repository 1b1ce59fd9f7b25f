// The plan the client test opens: declarations, a macro, and a mission with one
// error (an undeclared flag) on a line whose earlier text is not ASCII, so
// that its range checks the server's UTF-16 columns.
'use strict';

const BROKEN_LINE = '  simple say(text: "größe 😀") { turn_on: pth_found; }';
const FIXED_LINE = '  simple say(text: "größe 😀") { turn_on: path_found; }';

const lines = [
  '// Find a path to the end of the hallway.',
  'flags {localized = true,path_found, at_end}',
  'sensors{ obstacle }',
  'enum place { hall, p2 }',
  '',
  'operation plan_path(target: place);',
  'operation drive_path(speed: speed = 0.4 m/s);',
  'operation say(text: string);',
  '',
  'macro replan {',
  '  initial: !path_found;',
  '  final: path_found;',
  '  simple plan_path(target: hall) { turn_on: path_found; }',
  '}',
  '',
  'mission hallway {',
  '  initial: localized;',
  '  final: at_end;',
  BROKEN_LINE,
  '  simple plan_path(target: p2) { turn_on: path_found; }',
  '  simple drive_path() { initial: path_found, !obstacle; turn_on: at_end; }',
  '}',
  '',
];

const BROKEN = lines.join('\n');

// The 0-based line of the first line of `text` that contains `needle`, and
// the UTF-16 column of the needle in it (JavaScript strings are UTF-16).
function find(text, needle, nth = 0) {
  const all = text.split('\n');
  let seen = 0;
  for (let line = 0; line < all.length; line++) {
    let from = 0;
    for (;;) {
      const character = all[line].indexOf(needle, from);
      if (character < 0) break;
      if (seen++ === nth) return { line, character };
      from = character + 1;
    }
  }
  throw new Error(`\`${needle}\` (#${nth}) is not in the text`);
}

module.exports = { BROKEN, BROKEN_LINE, FIXED_LINE, find };
