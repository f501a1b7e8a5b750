// A bag read as the Foxglove app reads one: @mcap/core's indexed reader (the summary CRC
// checked as it opens, every chunk's CRC as it is read), each message decoded with
// @foxglove/rosmsg2-serialization from its channel's schema, and the data section's CRC
// computed with @foxglove/crc against the one the bag carries; and each chunk's own CRC as
// written (@mcap/core's stream reader), which a reader checks only where it is not 0.
//
//   node readbag.mjs BAG.mcap
//
// Prints one JSON object: per topic the messages read and decoded, and the CRCs; or
// {"error": ...} and exit status 1 where the reader refuses the file.
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { crc32Final, crc32Init, crc32Update } from "@foxglove/crc";
import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import { open } from "node:fs/promises";

const { parse } = rosmsg;
const { MessageReader } = serialization;

async function main(path) {
  const file = await open(path, "r");
  try {
    const readable = {
      size: async () => BigInt((await file.stat()).size),
      read: async (offset, size) => {
        const buffer = new Uint8Array(Number(size));
        await file.read(buffer, 0, Number(size), Number(offset));
        return buffer;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable });
    const readers = new Map();
    const topics = {};
    for (const [id, channel] of reader.channelsById) {
      const schema = reader.schemasById.get(channel.schemaId);
      readers.set(id, new MessageReader(parse(new TextDecoder().decode(schema.data),
        { ros2: true })));
      topics[channel.topic] = { schemaName: schema.name, encoding: channel.messageEncoding,
        read: 0, decoded: 0 };
    }
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      const topic = topics[reader.channelsById.get(message.channelId).topic];
      topic.read += 1;
      readers.get(message.channelId).readMessage(message.data);
      topic.decoded += 1;
    }
    // every byte before the data end record, the magic included (the MCAP spec's)
    let crc = crc32Init();
    const block = 1 << 20;
    for (let offset = 0n; offset < reader.dataEndOffset; offset += BigInt(block)) {
      const left = reader.dataEndOffset - offset;
      crc = crc32Update(crc, await readable.read(offset, left < block ? left : BigInt(block)));
    }
    const chunkCrcs = [];
    const stream = new McapStreamReader({ includeChunks: true, validateCrcs: true });
    stream.append(await readable.read(0n, await readable.size()));
    for (let record; (record = stream.nextRecord()) !== undefined;) {
      if (record.type === "Chunk") chunkCrcs.push(record.uncompressedCrc);
    }
    return {
      topics,
      chunks: reader.chunkIndexes.length,
      chunkCrcs,
      dataSectionCrc: reader.dataSectionCrc,
      dataSectionCrcComputed: crc32Final(crc),
      summaryCrc: reader.footer.summaryCrc,
    };
  } finally {
    await file.close();
  }
}

main(process.argv[2]).then(
  (result) => process.stdout.write(JSON.stringify(result) + "\n"),
  (error) => {
    process.stdout.write(JSON.stringify({ error: String(error?.message ?? error) }) + "\n",
      () => process.exit(1));
  });
