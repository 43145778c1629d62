// The Khronos glTF validator (npm gltf-validator) over glTF files that `imucap export --gltf` wrote.
//
//   node test/gltf_validate.mjs FILE.glb [FILE.gltf ...]
//
// Prints one JSON object on stdout: per file its counts of errors, warnings, infos and hints and every message
// (code, severity 0 error .. 3 hint, pointer, text). Exit codes: 0 the reports were made (the caller judges them),
// 1 a file could not be read or validated.
import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import validator from 'gltf-validator';

const reports = {};
for (const file of process.argv.slice(2)) {
  try {
    const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), {
      uri: basename(file),
      maxIssues: 100,
      // Every buffer is inside the file (GLB chunk or data URI): any other resource is a fault.
      externalResourceFunction: (uri) => Promise.reject(new Error(`external resource ${uri}`)),
    });
    reports[file] = {
      errors: report.issues.numErrors,
      warnings: report.issues.numWarnings,
      infos: report.issues.numInfos,
      hints: report.issues.numHints,
      messages: report.issues.messages.map((m) => ({
        code: m.code,
        severity: m.severity,
        pointer: m.pointer ?? '',
        message: m.message,
      })),
      animations: report.info?.animationCount,
    };
  } catch (e) {
    console.error(`gltf_validate: ${file}: ${e?.message ?? e}`);
    process.exit(1);
  }
}
console.log(JSON.stringify(reports, null, 1));
