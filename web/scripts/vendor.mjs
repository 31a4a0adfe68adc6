// Copies the page's libraries from node_modules (installed by `npm ci` at the versions pinned in
// package-lock.json) into web/vendor/, with their licences, and writes web/vendor/VERSIONS.
// `node scripts/vendor.mjs --check` copies nothing and exits 1 when a vendored file differs.
import { createHash } from 'node:crypto';
import { copyFileSync, mkdirSync, readFileSync, writeFileSync, existsSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const modules = join(web, 'node_modules');

/** What is vendored: package, files inside it, and where they go under web/vendor/. */
export const VENDORED = [
  {
    pkg: 'three',
    dest: 'three',
    files: [
      'LICENSE',
      'build/three.core.js',
      'build/three.module.js',
      'examples/jsm/controls/OrbitControls.js',
      'examples/jsm/loaders/GLTFLoader.js',
      'examples/jsm/exporters/GLTFExporter.js',
      'examples/jsm/utils/BufferGeometryUtils.js',
      'examples/jsm/utils/SkeletonUtils.js',
    ],
  },
  {
    pkg: '@pixiv/three-vrm',
    dest: 'three-vrm',
    files: ['LICENSE', 'lib/three-vrm.module.min.js'],
  },
];

const sha256 = (path) => createHash('sha256').update(readFileSync(path)).digest('hex');

function main() {
  const check = process.argv.includes('--check');
  const lines = [];
  let differ = 0;
  for (const { pkg, dest, files } of VENDORED) {
    const version = JSON.parse(readFileSync(join(modules, pkg, 'package.json'), 'utf8')).version;
    lines.push(`${pkg} ${version}`);
    for (const file of files) {
      const from = join(modules, pkg, file);
      const to = join(web, 'vendor', dest, file);
      if (check) {
        if (!existsSync(to) || sha256(from) !== sha256(to)) {
          console.error(`differs from ${pkg}@${version}: vendor/${dest}/${file}`);
          differ += 1;
        }
      } else {
        mkdirSync(dirname(to), { recursive: true });
        copyFileSync(from, to);
      }
      lines.push(`  ${dest}/${file} sha256:${sha256(from)}`);
    }
  }
  const versions = lines.join('\n') + '\n';
  const versionsPath = join(web, 'vendor', 'VERSIONS');
  if (check) {
    if (!existsSync(versionsPath) || readFileSync(versionsPath, 'utf8') !== versions) {
      console.error('vendor/VERSIONS differs');
      differ += 1;
    }
    if (differ) process.exit(1);
    console.log('vendor/ matches node_modules');
  } else {
    writeFileSync(versionsPath, versions);
    console.log(versions);
  }
}

main();
