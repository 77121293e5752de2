"""The tests' TFRecord and tf.train.Example encoder and the reader's parser: each reads what the other writes."""

import pytest

from tasksuccess.demos.tfrecord import encode_example, parse_example


def test_the_protobuf_decoder_reads_what_was_encoded():
    parsed = parse_example(encode_example({"a": [b"x", b"yz"], "b": [1.5, -2.0], "c": [3, 0, 300, -1]}))
    assert parsed == {"a": [b"x", b"yz"], "b": [1.5, -2.0], "c": [3, 0, 300, -1]}


def test_the_protobuf_decoder_reads_what_protobuf_itself_serialises():
    """tf.train.Example's schema built at run time, so the hand parser is checked against the real encoder."""
    pytest.importorskip("google.protobuf")
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    file = descriptor_pb2.FileDescriptorProto(name="example_for_test.proto", package="tensorflow", syntax="proto3")
    kinds = descriptor_pb2.FieldDescriptorProto
    repeated, optional = kinds.LABEL_REPEATED, kinds.LABEL_OPTIONAL
    for name, kind in (("BytesList", kinds.TYPE_BYTES), ("FloatList", kinds.TYPE_FLOAT),
                       ("Int64List", kinds.TYPE_INT64)):
        message = file.message_type.add(name=name)
        message.field.add(name="value", number=1, label=repeated, type=kind)
    feature = file.message_type.add(name="Feature")
    feature.oneof_decl.add(name="kind")
    for number, name in ((1, "BytesList"), (2, "FloatList"), (3, "Int64List")):
        feature.field.add(name=name.lower(), number=number, label=optional, type=kinds.TYPE_MESSAGE,
                          type_name=f".tensorflow.{name}", oneof_index=0)
    features = file.message_type.add(name="Features")
    entry = features.nested_type.add(name="FeatureEntry")
    entry.options.map_entry = True
    entry.field.add(name="key", number=1, label=optional, type=kinds.TYPE_STRING)
    entry.field.add(name="value", number=2, label=optional, type=kinds.TYPE_MESSAGE, type_name=".tensorflow.Feature")
    features.field.add(name="feature", number=1, label=repeated, type=kinds.TYPE_MESSAGE,
                       type_name=".tensorflow.Features.FeatureEntry")
    example = file.message_type.add(name="Example")
    example.field.add(name="features", number=1, label=optional, type=kinds.TYPE_MESSAGE,
                      type_name=".tensorflow.Features")
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file)
    Example = message_factory.GetMessageClass(pool.FindMessageTypeByName("tensorflow.Example"))

    message = Example()
    message.features.feature["image"].byteslist.value.extend([b"\x89PNG", b""])
    message.features.feature["reward"].floatlist.value.extend([0.0, 1.0, -0.25])
    message.features.feature["is_last"].int64list.value.extend([0, 1, -5, 2**40])
    message.features.feature["empty"].int64list.SetInParent()
    assert parse_example(message.SerializeToString()) == {"image": [b"\x89PNG", b""], "reward": [0.0, 1.0, -0.25],
                                                          "is_last": [0, 1, -5, 2**40], "empty": []}


def test_a_field_that_runs_past_its_message_is_refused_not_cut():
    data = encode_example({"steps/reward": [1.0, 0.0]})
    with pytest.raises(ValueError, match="runs past the end"):
        parse_example(data[:-3])
