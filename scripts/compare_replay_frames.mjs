// Compares the frames two egoexo-server binaries serve for the same recorded dive, byte for
// byte: a refactoring of the server must not change what a replay shows (issue 20).
//   node scripts/compare_replay_frames.mjs OLD_SERVER NEW_SERVER RECORDING
// (tests/lib/replay_frames.mjs: several dive times, paused; the camera, trailing and orbit views.)
// It prints one line per frame and exits 1 on a difference.
import { replayViews, compareViews } from '../tests/lib/replay_frames.mjs';

const [oldBin, newBin, rec] = process.argv.slice(2);
if (!rec) {
  console.error('usage: node scripts/compare_replay_frames.mjs OLD_SERVER NEW_SERVER RECORDING');
  process.exit(2);
}
const a = await replayViews(oldBin, rec);
const b = await replayViews(newBin, rec);
const differ = compareViews(a, b);
console.log(`${a.length - differ} passed, ${differ} failed`);
process.exit(differ ? 1 : 0);
