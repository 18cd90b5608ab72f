// Bundles src/main.js (three.js, three-vrm) into dist/app.js and copies the page, the style
// and the audio worklet (which the browser loads as its own module) beside it.
import { build } from 'esbuild';
import { copyFileSync, mkdirSync } from 'node:fs';

mkdirSync('dist', { recursive: true });
await build({
  entryPoints: ['src/main.js'],
  bundle: true,
  format: 'esm',
  target: 'es2020',
  minify: true,
  sourcemap: true,
  outfile: 'dist/app.js',
  logLevel: 'warning',
});
for (const f of ['index.html', 'style.css', 'pcm-worklet.js']) copyFileSync(`src/${f}`, `dist/${f}`);
console.log('web: dist/ built');
