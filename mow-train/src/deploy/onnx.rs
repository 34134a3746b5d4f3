//! `mow-train export --format onnx`: the deployed policy as an ONNX model, for tools outside
//! mow (onnxruntime, tract, ROS stacks).
//!
//! The graph computes what `mow_policy::Policy::act` computes: input `obs` (float, shape
//! `[batch, obs_dim]`), the frozen normaliser `Clip((obs - mean) * inv_std, -clip, clip)`, the
//! actor's mean network (`MatMul` + `Add` per layer, `Relu` or `Tanh` between), and the action
//! bounds `Max(Min(u, high), low)`; output `action` (float, `[batch, act_dim]`). Only the actor:
//! the critics and W are the controller's monitor, not the policy. ONNX IR version 8, opset 13.
//! A preference-conditioned policy (`ppo-pref`) has a second input, `preference` (float,
//! `[batch, objectives]`, the raw weights as `Policy::set_preference` takes them): the first
//! layer is `obs_part . W_obs + preference . W_pref + b`, its weight split at the observation's
//! rows (no Concat, so no attribute).
//!
//! The messages are the few of `onnx.proto` the graph needs, encoded with prost (field numbers as
//! in `onnx.proto`; `oneof` members written as the optional fields they are on the wire).

use prost::Message;

use super::policy::PolicySnapshot;

const FLOAT: i32 = 1;

#[derive(Clone, PartialEq, Message)]
struct ModelProto {
    #[prost(int64, tag = "1")]
    ir_version: i64,
    #[prost(string, tag = "2")]
    producer_name: String,
    #[prost(string, tag = "3")]
    producer_version: String,
    #[prost(string, tag = "6")]
    doc_string: String,
    #[prost(message, optional, tag = "7")]
    graph: Option<GraphProto>,
    #[prost(message, repeated, tag = "8")]
    opset_import: Vec<OperatorSetIdProto>,
}

#[derive(Clone, PartialEq, Message)]
struct OperatorSetIdProto {
    #[prost(string, tag = "1")]
    domain: String,
    #[prost(int64, tag = "2")]
    version: i64,
}

#[derive(Clone, PartialEq, Message)]
struct GraphProto {
    #[prost(message, repeated, tag = "1")]
    node: Vec<NodeProto>,
    #[prost(string, tag = "2")]
    name: String,
    #[prost(message, repeated, tag = "5")]
    initializer: Vec<TensorProto>,
    #[prost(message, repeated, tag = "11")]
    input: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "12")]
    output: Vec<ValueInfoProto>,
}

#[derive(Clone, PartialEq, Message)]
struct NodeProto {
    #[prost(string, repeated, tag = "1")]
    input: Vec<String>,
    #[prost(string, repeated, tag = "2")]
    output: Vec<String>,
    #[prost(string, tag = "3")]
    name: String,
    #[prost(string, tag = "4")]
    op_type: String,
}

#[derive(Clone, PartialEq, Message)]
struct TensorProto {
    #[prost(int64, repeated, packed = "false", tag = "1")]
    dims: Vec<i64>,
    #[prost(int32, tag = "2")]
    data_type: i32,
    #[prost(string, tag = "8")]
    name: String,
    #[prost(bytes = "vec", tag = "9")]
    raw_data: Vec<u8>,
}

#[derive(Clone, PartialEq, Message)]
struct ValueInfoProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(message, optional, tag = "2")]
    r#type: Option<TypeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TypeProto {
    #[prost(message, optional, tag = "1")]
    tensor_type: Option<TensorTypeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TensorTypeProto {
    #[prost(int32, tag = "1")]
    elem_type: i32,
    #[prost(message, optional, tag = "2")]
    shape: Option<TensorShapeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TensorShapeProto {
    #[prost(message, repeated, tag = "1")]
    dim: Vec<Dimension>,
}

#[derive(Clone, PartialEq, Message)]
struct Dimension {
    #[prost(int64, optional, tag = "1")]
    dim_value: Option<i64>,
    #[prost(string, optional, tag = "2")]
    dim_param: Option<String>,
}

fn tensor(name: &str, dims: &[usize], values: &[f32]) -> TensorProto {
    TensorProto {
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: FLOAT,
        name: name.into(),
        raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
    }
}

fn node(op: &str, inputs: &[&str], output: &str) -> NodeProto {
    NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        name: format!("{op}_{output}"),
        op_type: op.into(),
    }
}

fn value(name: &str, width: usize) -> ValueInfoProto {
    let dim = vec![
        Dimension { dim_value: None, dim_param: Some("batch".into()) },
        Dimension { dim_value: Some(width as i64), dim_param: None },
    ];
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto { elem_type: FLOAT, shape: Some(TensorShapeProto { dim }) }),
        }),
    }
}

/// The ONNX model of `snap`'s deterministic policy (see the module doc).
pub fn actor_onnx(snap: &PolicySnapshot, project_version: &str) -> Vec<u8> {
    let (obs, act) = (snap.obs_mean.len(), snap.action_low.len());
    let mut init = vec![
        tensor("obs_mean", &[obs], &snap.obs_mean),
        tensor("obs_inv_std", &[obs], &snap.obs_inv_std),
        tensor("obs_clip_low", &[], &[-snap.obs_clip]),
        tensor("obs_clip_high", &[], &[snap.obs_clip]),
        tensor("action_low", &[act], &snap.action_low),
        tensor("action_high", &[act], &snap.action_high),
    ];
    let mut nodes = vec![
        node("Sub", &["obs", "obs_mean"], "centred"),
        node("Mul", &["centred", "obs_inv_std"], "scaled"),
        node("Clip", &["scaled", "obs_clip_low", "obs_clip_high"], "x0"),
    ];
    let hidden_op = match snap.activation {
        mow_core::nn::Activation::Tanh => "Tanh",
        mow_core::nn::Activation::Relu => "Relu",
    };
    let last = snap.actor.layers.len() - 1;
    let pref = snap.preference_dim;
    let mut x = "x0".to_string();
    for (k, l) in snap.actor.layers.iter().enumerate() {
        let (w, b, m, y) =
            (format!("actor_{k}_weight"), format!("actor_{k}_bias"), format!("mm{k}"), format!("pre{k}"));
        // mow's input-major weight[i * outputs + o] is the row-major [inputs, outputs] matrix.
        if k == 0 && pref > 0 {
            // The observation's rows, then the preference's.
            let split = (l.inputs - pref) * l.outputs;
            init.push(tensor(&w, &[l.inputs - pref, l.outputs], &l.weight[..split]));
            init.push(tensor("actor_0_preference_weight", &[pref, l.outputs], &l.weight[split..]));
            nodes.push(node("MatMul", &[&x, &w], "mm0_obs"));
            nodes.push(node("MatMul", &["preference", "actor_0_preference_weight"], "mm0_preference"));
            nodes.push(node("Add", &["mm0_obs", "mm0_preference"], &m));
        } else {
            init.push(tensor(&w, &[l.inputs, l.outputs], &l.weight));
            nodes.push(node("MatMul", &[&x, &w], &m));
        }
        init.push(tensor(&b, &[l.outputs], &l.bias));
        nodes.push(node("Add", &[&m, &b], &y));
        if k == last {
            x = y;
        } else {
            let h = format!("x{}", k + 1);
            nodes.push(node(hidden_op, &[&y], &h));
            x = h;
        }
    }
    nodes.push(node("Min", &[&x, "action_high"], "below_high"));
    nodes.push(node("Max", &["below_high", "action_low"], "action"));
    let p = &snap.provenance;
    let model = ModelProto {
        ir_version: 8,
        producer_name: "mow".into(),
        producer_version: project_version.into(),
        doc_string: format!(
            "deterministic policy (actor mean, normalised and clipped) of {} {} seed {}, {} env steps",
            p.env_id, p.algorithm, p.seed, p.env_steps
        ),
        graph: Some(GraphProto {
            node: nodes,
            name: "mow_policy".into(),
            initializer: init,
            input: if pref > 0 { vec![value("obs", obs), value("preference", pref)] } else { vec![value("obs", obs)] },
            output: vec![value("action", act)],
        }),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: 13 }],
    };
    model.encode_to_vec()
}
