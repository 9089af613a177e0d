// Uploads a survey bundle to rfsurvey serve with the stock tus-js-client
// (npm), as tests/tus_js_test.cc runs it:
//   node upload.cjs URL TOKEN BUNDLE SHA256 CHUNK_BYTES
// It sends the first chunk, aborts, then resumes from the upload URL with a
// new Upload object (HEAD, then PATCH from the server's offset) and prints
// {"url": ..., "resumed_from": ...} on success.
'use strict';
const fs = require('fs');
const path = require('path');
const tus = require('tus-js-client');

const [url, token, bundle, sha256, chunk] = process.argv.slice(2);
if (!url || !token || !bundle || !sha256 || !chunk) {
  console.error('usage: node upload.cjs URL TOKEN BUNDLE SHA256 CHUNK_BYTES');
  process.exit(2);
}
const data = fs.readFileSync(bundle);
const common = {
  endpoint: url + '/api/v1/uploads',
  headers: {Authorization: 'Bearer ' + token},
  metadata: {filename: path.basename(bundle), sha256: sha256},
  chunkSize: Number(chunk),
  retryDelays: [0, 100, 500, 1000],
};

function fail(where, error) {
  console.error('tus-js-client ' + where + ': ' + error);
  process.exit(1);
}

let firstUrl = null;
const first = new tus.Upload(data, {
  ...common,
  onError: (e) => fail('first upload', e),
  onChunkComplete: (chunkSize, accepted) => {
    if (firstUrl === null) {
      firstUrl = first.url;
      first.abort().then(() => resume(accepted));
    }
  },
});

function resume(acceptedBefore) {
  const second = new tus.Upload(data, {
    ...common,
    uploadUrl: firstUrl,
    onError: (e) => fail('resumed upload', e),
    onSuccess: () => {
      console.log(JSON.stringify({url: second.url, resumed_from: acceptedBefore}));
    },
  });
  second.start();
}

first.start();
