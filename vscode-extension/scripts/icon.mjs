// Draws the extension's icon, images/icon.png (128×128, RGBA): a small state
// graph on a dark tile — three states, the transitions between them, and the
// one a repair changed in the orange of unrepairable parameters leading to a
// state filled in the green of repairable ones. Shapes are signed distances
// sampled 4×4 per pixel; the PNG is written with zlib, nothing else, so the
// icon can be redrawn anywhere: `node scripts/icon.mjs`.

import { mkdirSync, writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { deflateSync } from "node:zlib";

const SIZE = 128;
const SAMPLES = 4;

const colour = (hex) => [parseInt(hex.slice(1, 3), 16), parseInt(hex.slice(3, 5), 16), parseInt(hex.slice(5, 7), 16)];
const TILE = colour("#1E2B38");
const INK = colour("#E6EDF3");
const EDGE = colour("#9FB0C0");
const REPAIRED = colour("#E2954A");
const TARGET = colour("#4EC96B");

// Each shape: a test `inside(x, y)` and its colour, painted in order.
const shapes = [];

function roundedSquare(size, radius, fill) {
    shapes.push({
        fill,
        inside: (x, y) => {
            const dx = Math.max(Math.abs(x - size / 2) - (size / 2 - radius), 0);
            const dy = Math.max(Math.abs(y - size / 2) - (size / 2 - radius), 0);
            return Math.hypot(dx, dy) <= radius;
        },
    });
}

function disc(cx, cy, r, fill) {
    shapes.push({ fill, inside: (x, y) => Math.hypot(x - cx, y - cy) <= r });
}

function ring(cx, cy, r, width, fill) {
    shapes.push({ fill, inside: (x, y) => Math.abs(Math.hypot(x - cx, y - cy) - r) <= width / 2 });
}

function segmentDistance(x, y, ax, ay, bx, by) {
    const vx = bx - ax;
    const vy = by - ay;
    const t = Math.max(0, Math.min(1, ((x - ax) * vx + (y - ay) * vy) / (vx * vx + vy * vy)));
    return Math.hypot(x - (ax + t * vx), y - (ay + t * vy));
}

function triangle([ax, ay], [bx, by], [cx, cy], fill) {
    const side = (px, py, qx, qy, x, y) => (qx - px) * (y - py) - (qy - py) * (x - px);
    shapes.push({
        fill,
        inside: (x, y) => {
            const s1 = side(ax, ay, bx, by, x, y);
            const s2 = side(bx, by, cx, cy, x, y);
            const s3 = side(cx, cy, ax, ay, x, y);
            return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
        },
    });
}

/** A transition from the state at `from` to the one at `to` (both of radius `r`), with an arrowhead. */
function arrow(from, to, r, width, fill) {
    const [fx, fy] = from;
    const [tx, ty] = to;
    const length = Math.hypot(tx - fx, ty - fy);
    const ux = (tx - fx) / length;
    const uy = (ty - fy) / length;
    const gap = r + width;
    const head = 11;
    const start = [fx + ux * gap, fy + uy * gap];
    const tip = [tx - ux * gap, ty - uy * gap];
    const base = [tip[0] - ux * head, tip[1] - uy * head];
    shapes.push({ fill, inside: (x, y) => segmentDistance(x, y, start[0], start[1], base[0], base[1]) <= width / 2 });
    triangle(tip, [base[0] - uy * head * 0.6, base[1] + ux * head * 0.6], [base[0] + uy * head * 0.6, base[1] - ux * head * 0.6], fill);
}

const R = 15;
const A = [33, 38];
const B = [95, 38];
const C = [64, 94];

roundedSquare(SIZE, 26, TILE);
arrow(A, B, R, 4.5, EDGE);
arrow(B, C, R, 4.5, EDGE);
arrow(A, C, R, 5.5, REPAIRED);
disc(C[0], C[1], R - 1, TARGET);
ring(A[0], A[1], R - 2, 5, INK);
ring(B[0], B[1], R - 2, 5, INK);
ring(C[0], C[1], R - 2, 5, INK);
// The start state's entry: a short stroke into A from the tile's edge.
shapes.push({ fill: INK, inside: (x, y) => segmentDistance(x, y, 6, A[1], A[0] - R - 3, A[1]) <= 2.25 });

const pixels = Buffer.alloc(SIZE * (SIZE * 4 + 1));
for (let py = 0; py < SIZE; py++) {
    const row = py * (SIZE * 4 + 1);
    pixels[row] = 0; // PNG filter: none
    for (let px = 0; px < SIZE; px++) {
        let r = 0, g = 0, b = 0, a = 0;
        for (let sy = 0; sy < SAMPLES; sy++) {
            for (let sx = 0; sx < SAMPLES; sx++) {
                const x = px + (sx + 0.5) / SAMPLES;
                const y = py + (sy + 0.5) / SAMPLES;
                let painted;
                for (const shape of shapes) if (shape.inside(x, y)) painted = shape.fill;
                if (painted) {
                    r += painted[0];
                    g += painted[1];
                    b += painted[2];
                    a += 1;
                }
            }
        }
        const at = row + 1 + px * 4;
        // Colour averaged over the covered samples; coverage is the alpha.
        pixels[at] = a ? Math.round(r / a) : 0;
        pixels[at + 1] = a ? Math.round(g / a) : 0;
        pixels[at + 2] = a ? Math.round(b / a) : 0;
        pixels[at + 3] = Math.round((255 * a) / (SAMPLES * SAMPLES));
    }
}

const CRC_TABLE = Array.from({ length: 256 }, (_, n) => {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    return c >>> 0;
});

function crc32(bytes) {
    let c = 0xffffffff;
    for (const byte of bytes) c = CRC_TABLE[(c ^ byte) & 0xff] ^ (c >>> 8);
    return (c ^ 0xffffffff) >>> 0;
}

function chunk(type, data) {
    const length = Buffer.alloc(4);
    length.writeUInt32BE(data.length);
    const body = Buffer.concat([Buffer.from(type, "ascii"), data]);
    const crc = Buffer.alloc(4);
    crc.writeUInt32BE(crc32(body));
    return Buffer.concat([length, body, crc]);
}

const header = Buffer.alloc(13);
header.writeUInt32BE(SIZE, 0);
header.writeUInt32BE(SIZE, 4);
header[8] = 8; // bits per channel
header[9] = 6; // RGBA
const png = Buffer.concat([
    Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
    chunk("IHDR", header),
    chunk("IDAT", deflateSync(pixels, { level: 9 })),
    chunk("IEND", Buffer.alloc(0)),
]);

const out = join(dirname(fileURLToPath(import.meta.url)), "..", "images", "icon.png");
mkdirSync(dirname(out), { recursive: true });
writeFileSync(out, png);
console.log(`icon: wrote ${out} (${png.length} bytes)`);
