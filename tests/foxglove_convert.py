"""Re-writes a ROS 2 image bag (as `pushdrag synth --image-bag mcap` writes it) as Foxglove messages:
`protobuf` through the foxglove-sdk MCAP writer, `json` through the mcap writer with jsonschema
schemas. Messages without a Foxglove schema (Detection3DArray) are copied as they are.
Usage: foxglove_convert.py ROS2_BAG.mcap OUT.mcap protobuf|json"""
import base64, json, sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

source, out, mode = sys.argv[1], sys.argv[2], sys.argv[3]

def stamp(header):
    return header.stamp.sec, header.stamp.nanosec

def image_fields(m):
    return dict(frame_id=m.header.frame_id, width=m.width, height=m.height,
                encoding=m.encoding, step=m.step, data=bytes(m.data))

def calibration_fields(m):
    return dict(frame_id=m.header.frame_id, width=m.width, height=m.height,
                distortion_model=m.distortion_model, D=list(m.d), K=list(m.k),
                R=list(m.r), P=list(m.p))

def transform_fields(t):
    tr, q = t.transform.translation, t.transform.rotation
    return dict(parent_frame_id=t.header.frame_id, child_frame_id=t.child_frame_id,
                translation=dict(x=tr.x, y=tr.y, z=tr.z), rotation=dict(x=q.x, y=q.y, z=q.z, w=q.w))

FOXGLOVE = {"sensor_msgs/msg/Image": "foxglove.RawImage",
            "sensor_msgs/msg/CompressedImage": "foxglove.CompressedImage",
            "sensor_msgs/msg/CameraInfo": "foxglove.CameraCalibration",
            "tf2_msgs/msg/TFMessage": "foxglove.FrameTransforms"}

def converted(schema_name, m):
    """(foxglove schema, fields, stamp) of a ROS message, or None to copy it as it is."""
    if schema_name == "sensor_msgs/msg/Image":
        return image_fields(m), stamp(m.header)
    if schema_name == "sensor_msgs/msg/CompressedImage":
        return dict(frame_id=m.header.frame_id, format=m.format, data=bytes(m.data)), stamp(m.header)
    if schema_name == "sensor_msgs/msg/CameraInfo":
        return calibration_fields(m), stamp(m.header)
    if schema_name == "tf2_msgs/msg/TFMessage":
        return dict(transforms=[dict(transform_fields(t), timestamp=stamp(t.header)) for t in m.transforms]), None
    return None

with open(source, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    items = list(reader.iter_decoded_messages())

if mode == "protobuf":
    import foxglove
    from foxglove import Channel, Schema
    from foxglove.channels import RawImageChannel, CompressedImageChannel, CameraCalibrationChannel, FrameTransformsChannel
    from foxglove.messages import (RawImage, CompressedImage, CameraCalibration, FrameTransform,
                                  FrameTransforms, Timestamp, Vector3, Quaternion)
    kinds = {"foxglove.RawImage": (RawImageChannel, RawImage),
             "foxglove.CompressedImage": (CompressedImageChannel, CompressedImage),
             "foxglove.CameraCalibration": (CameraCalibrationChannel, CameraCalibration)}
    writer = foxglove.open_mcap(out, allow_overwrite=True)
    channels = {}
    for schema, channel, message, decoded in items:
        made = converted(schema.name, decoded)
        key = channel.topic
        if made is None:
            if key not in channels:
                channels[key] = Channel(key, message_encoding=channel.message_encoding,
                                        schema=Schema(name=schema.name, encoding=schema.encoding, data=schema.data))
            channels[key].log(message.data, log_time=message.log_time)
            continue
        fields, time = made
        name = FOXGLOVE[schema.name]
        if name == "foxglove.FrameTransforms":
            if key not in channels:
                channels[key] = FrameTransformsChannel(key)
            transforms = [FrameTransform(timestamp=Timestamp(*t["timestamp"]), parent_frame_id=t["parent_frame_id"],
                                         child_frame_id=t["child_frame_id"], translation=Vector3(**t["translation"]),
                                         rotation=Quaternion(**t["rotation"])) for t in fields["transforms"]]
            channels[key].log(FrameTransforms(transforms=transforms), log_time=message.log_time)
            continue
        channel_type, message_type = kinds[name]
        if key not in channels:
            channels[key] = channel_type(key)
        channels[key].log(message_type(timestamp=Timestamp(*time), **fields), log_time=message.log_time)
    writer.close()
else:
    from mcap.writer import Writer
    def json_schema(name, fields):
        return json.dumps({"title": name, "type": "object",
                           "properties": {f: {} for f in fields}}).encode()
    def jsonable(value):
        if isinstance(value, bytes):
            return base64.b64encode(value).decode()
        if isinstance(value, dict):
            return {k: jsonable(v) for k, v in value.items()}
        if isinstance(value, list):
            return [jsonable(v) for v in value]
        if isinstance(value, tuple):
            return {"sec": value[0], "nsec": value[1]}
        return value
    with open(out, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="pushdrag foxglove test")
        channel_ids, schema_ids = {}, {}
        for schema, channel, message, decoded in items:
            made = converted(schema.name, decoded)
            if made is None:
                name, encoding, data, message_encoding = schema.name, schema.encoding, schema.data, channel.message_encoding
                payload = message.data
            else:
                fields, time = made
                if time is not None:
                    fields = dict(fields, timestamp=time)
                name, encoding, message_encoding = FOXGLOVE[schema.name], "jsonschema", "json"
                data = json_schema(name, fields)
                payload = json.dumps(jsonable(fields)).encode()
            if name not in schema_ids:
                schema_ids[name] = writer.register_schema(name=name, encoding=encoding, data=data)
            if channel.topic not in channel_ids:
                channel_ids[channel.topic] = writer.register_channel(
                    topic=channel.topic, message_encoding=message_encoding, schema_id=schema_ids[name])
            writer.add_message(channel_id=channel_ids[channel.topic], log_time=message.log_time,
                               publish_time=message.publish_time, data=payload)
        writer.finish()
print("ok")
