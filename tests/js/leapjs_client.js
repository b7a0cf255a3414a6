// The official leapjs client (npm leapjs 0.6.4, Node) against a Leap WebSocket server: one JSON a line.
// usage: node leapjs_client.js PORT FRAMES
const Leap = require('leapjs');
const port = parseInt(process.argv[2], 10);
const want = parseInt(process.argv[3], 10);
const controller = new Leap.Controller({host: '127.0.0.1', port: port, background: true, enableGestures: true});
const out = (o) => process.stdout.write(JSON.stringify(o) + '\n');
let n = 0;
controller.on('ready', () => out({type: 'ready', version: controller.connection.opts.requestProtocolVersion,
                                  serviceVersion: controller.connection.protocol.serviceVersion}));
controller.on('deviceStreaming', () => out({type: 'deviceStreaming'}));
controller.on('deviceFrame', (frame) => {
  n += 1;
  out({type: 'frame', id: frame.id, timestamp: frame.timestamp, valid: frame.valid,
       hands: frame.hands.map((h) => ({id: h.id, type: h.type, palm: h.palmPosition})),
       fingers: frame.fingers.length, gestures: frame.gestures.map((g) => g.type)});
  if (n >= want) { controller.disconnect(); process.exit(0); }
});
controller.connect();
setTimeout(() => { out({type: 'timeout', frames: n}); process.exit(2); }, 20000);
