// Prints the Khronos glTF-Validator's JSON report for one glTF/GLB file.
// Usage: node gltf_validate.js NODE_MODULES_DIR FILE
// (the folder holding gltf-validator, e.g. .ci/node/node_modules).
const path = require('path');
const fs = require('fs');
const validator = require(path.resolve(process.argv[2], 'gltf-validator'));
const file = process.argv[3];
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
  })
  .then((report) => console.log(JSON.stringify(report, null, 1)))
  .catch((error) => {
    console.error(String(error));
    process.exit(1);
  });
