// A Foxglove WebSocket client driven by a test: @foxglove/ws-protocol's FoxgloveClient
// (the protocol's own client, as the Foxglove app speaks it) over `ws`, messages decoded
// with @foxglove/rosmsg2-serialization from the schema each channel advertises.
//
//   node probe.mjs ws://127.0.0.1:8765
//
// Reads commands, one JSON object a line, on stdin; writes what it sees, one JSON object a
// line, on stdout (see benchmarks/foxglove.py, Probe).  Exits when stdin closes or on "close".
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import readline from "node:readline";
import WebSocket from "ws";

// (CommonJS packages: their exports through the default import)
const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader, MessageWriter } = serialization;

const url = process.argv[2];
// foxglove-sdk's server speaks foxglove.sdk.v1, foxglove_bridge foxglove.websocket.v1
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });

const channels = new Map();      // channel id -> {channel, reader}
const subscriptions = new Map(); // subscription id -> {topic, reader, seen, keep}
const services = new Map();      // name -> {service, writer, reader}
const calls = new Map();         // call id -> service name

function say(event, then) {
  process.stdout.write(JSON.stringify(event, (_, value) =>
    typeof value === "bigint" ? value.toString() : value) + "\n", then);
}
// (a pipe is written asynchronously: exit once what is written has gone)
const end = () => say({ event: "end" }, () => process.exit(0));

// (a small Buffer is a view into a shared pool: only its own bytes)
const view = (bytes) => new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);

function readerOf(schemaEncoding, schema) {
  return schemaEncoding === "ros2msg" ? new MessageReader(parse(schema, { ros2: true })) : null;
}

client.on("open", () => say({ event: "open", protocol: ws.protocol }));
client.on("error", (error) => say({ event: "error", message: String(error?.message ?? error) }));
// the server went: what each subscription got, then the end
client.on("close", (event) => {
  commands.report({ stamps: keptStamps });
  say({ event: "close", code: event?.code });
  end();
});
client.on("serverInfo", (info) => say({ event: "serverInfo", name: info.name,
  capabilities: info.capabilities, supportedEncodings: info.supportedEncodings }));
client.on("status", (status) => say({ event: "status", level: status.level,
  message: status.message }));
client.on("advertise", (added) => {
  for (const channel of added) {
    let reader = null, problem = null;
    try { reader = readerOf(channel.schemaEncoding, channel.schema); }
    catch (error) { problem = String(error.message); }
    channels.set(channel.id, { channel, reader });
    say({ event: "advertise", topic: channel.topic, encoding: channel.encoding,
      schemaName: channel.schemaName, schemaEncoding: channel.schemaEncoding,
      schemaProblem: problem });
    subscribeIfWanted(channels.get(channel.id));
  }
});
client.on("unadvertise", (ids) => say({ event: "unadvertise",
  topics: ids.map((id) => channels.get(id)?.channel.topic) }));
client.on("advertiseServices", (added) => {
  for (const service of added) {
    const request = service.request, response = service.response;
    services.set(service.name, { service,
      writer: new MessageWriter(parse(request.schema, { ros2: true })),
      reader: new MessageReader(parse(response.schema, { ros2: true })) });
    say({ event: "advertiseService", name: service.name, type: service.type,
      requestEncoding: request.encoding, requestSchemaName: request.schemaName });
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const subscription = subscriptions.get(subscriptionId);
  if (!subscription) return;
  subscription.count += 1;
  let message;
  try { message = subscription.reader.readMessage(data); }
  catch (error) { subscription.failures += 1; return; }
  const stamp = message?.header?.stamp;
  if (stamp && keptStamps.includes(subscription.topic)) {
    subscription.stamps.push(String(BigInt(stamp.sec) * 1000000000n + BigInt(stamp.nanosec)));
  }
  if (subscription.shown < subscription.show) {
    subscription.shown += 1;
    say({ event: "message", topic: subscription.topic, logTime: timestamp, message });
  }
});
client.on("parameterValues", ({ parameters, id }) => say({ event: "parameterValues", id,
  parameters }));
client.on("serviceCallResponse", ({ serviceId, callId, encoding, data }) => {
  const name = calls.get(callId);
  say({ event: "serviceCallResponse", service: name, callId, encoding,
    response: services.get(name).reader.readMessage(data) });
});
client.on("serviceCallFailure", ({ callId, message }) => say({ event: "serviceCallFailure",
  service: calls.get(callId), callId, message }));

const wanted = [];               // [{topics (null: every one), show}]
let keptStamps = [];             // topics whose header stamps the report lists
function subscribeIfWanted({ channel, reader }) {
  const want = wanted.find(({ topics }) => !topics || topics.includes(channel.topic));
  if (!want || [...subscriptions.values()].some((s) => s.channelId === channel.id)) return;
  const id = client.subscribe(channel.id);
  subscriptions.set(id, { channelId: channel.id, topic: channel.topic, reader,
    show: want.show, shown: 0, count: 0, failures: 0, stamps: [] });
  say({ event: "subscribed", topic: channel.topic });
}

const commands = {
  // subscribe to `topics` (all advertised channels if absent), printing the first `show`
  // messages of each decoded; "report" prints what each has received
  // (now, and each one advertised later); `stamps`: topics whose header stamps to keep
  subscribe({ topics = null, show = 0, stamps = [] }) {
    wanted.push({ topics, show });
    keptStamps = [...keptStamps, ...stamps];
    for (const entry of channels.values()) subscribeIfWanted(entry);
  },
  report({ stamps = [] }) {
    const topics = {};
    for (const s of subscriptions.values()) {
      topics[s.topic] = { count: s.count, failures: s.failures,
        stamps: stamps.includes(s.topic) ? s.stamps : undefined };
    }
    say({ event: "report", topics });
  },
  get({ names, id }) { client.getParameters(names, id); },
  set({ parameters, id }) { client.setParameters(parameters, id); },
  subscribeParameters({ names }) { client.subscribeParameterUpdates(names); },
  call({ service, request, callId }) {
    const { service: advertised, writer } = services.get(service);
    calls.set(callId, service);
    client.sendServiceCallRequest({ serviceId: advertised.id, callId,
      encoding: advertised.request.encoding, data: view(writer.writeMessage(request)) });
  },
  // what no well-behaved client sends: the bridge must answer and go on
  callRaw({ service, hex, callId }) {
    const { service: advertised } = services.get(service);
    calls.set(callId, service);
    client.sendServiceCallRequest({ serviceId: advertised.id, callId,
      encoding: advertised.request.encoding, data: view(Buffer.from(hex, "hex")) });
  },
  rawText({ text }) { ws.send(text); },
  rawBinary({ hex }) { ws.send(Buffer.from(hex, "hex")); },
  close() { client.close(); },
};

readline.createInterface({ input: process.stdin }).on("line", (line) => {
  if (!line.trim()) return;
  const command = JSON.parse(line);
  try { commands[command.op](command); }
  catch (error) { say({ event: "commandError", op: command.op, message: String(error.message) }); }
}).on("close", () => { client.close(); end(); });
