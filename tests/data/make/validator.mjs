// Runs the Khronos glTF-Validator on every file of a corpus folder written by
// tests/validator.rs (its index.tsv: id, sha256, file name) and prints one
// line per file: id, sha256, "valid" or "error", and the distinct
// "CODE /json/pointer" pairs of its errors (severity 0), sorted, joined by
// ';' (UNDETECTED_FORMAT: the validator threw instead of reporting), and
// the distinct codes of its warnings (severity 1).
import fs from 'fs';
import path from 'path';
import { createRequire } from 'module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');
const dir = process.argv[2];
const index = fs.readFileSync(path.join(dir, 'index.tsv'), 'utf8').trim().split('\n');
console.log(`# gltf-validator ${validator.version()}: id, sha256 of the file, verdict, errors, warnings; written by tests/data/make/validator.sh`);
for (const line of index) {
  const [id, sha, name] = line.split('\t');
  const bytes = new Uint8Array(fs.readFileSync(path.join(dir, name)));
  let errors;
  let warnings = [];
  try {
    const report = await validator.validateBytes(bytes, {
      uri: name,
      maxIssues: 0,
      externalResourceFunction: (uri) => Promise.reject(new Error(`no external resources (${uri})`)),
    });
    errors = [...new Set(report.issues.messages
      .filter((m) => m.severity === 0)
      .map((m) => `${m.code} ${m.pointer ?? ''}`.trim()))].sort();
    warnings = [...new Set(report.issues.messages
      .filter((m) => m.severity === 1)
      .map((m) => m.code))].sort();
  } catch (e) {
    // The validator throws, instead of reporting, on bytes that are
    // neither JSON nor GLB ("could not detect glTF format"): an error.
    errors = ['UNDETECTED_FORMAT'];
  }
  console.log([id, sha, errors.length ? 'error' : 'valid', errors.join(';'), warnings.join(';')].join('\t'));
}
