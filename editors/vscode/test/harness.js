// A minimal runner for the Node checks of the extension: each check prints
// `PASS: name` or `FAIL: name -- why`; the process exits 1 when one failed.
'use strict';

const checks = [];

function check(name, body) {
  checks.push({ name, body });
}

async function run() {
  let failed = 0;
  for (const { name, body } of checks) {
    try {
      await body();
      console.log(`PASS: ${name}`);
    } catch (error) {
      failed += 1;
      console.log(`FAIL: ${name} -- ${String(error && error.message ? error.message : error).replace(/\n/g, ' ')}`);
    }
  }
  process.exitCode = failed > 0 ? 1 : 0;
}

module.exports = { check, run };
