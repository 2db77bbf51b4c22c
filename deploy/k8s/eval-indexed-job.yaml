# The shards of one `rememnav eval` as a Kubernetes Indexed Job (docs/distributed.md,
# "Kubernetes"): pod I (JOB_COMPLETION_INDEX, 0-based) runs shard I+1 of 8 into
# /runs/eval/shard-I on a shared volume.
#
#   kubectl create secret generic rememnav-api-keys --from-literal=openai-api-key="$KEY"
#   kubectl apply -f deploy/k8s/eval-indexed-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/rememnav-eval
#   kubectl apply -f deploy/k8s/eval-merge-job.yaml
#
# The number of shards is written three times and must agree (tests/deploy.rs checks it):
# `completions`, `parallelism` (all shards at once; lower it to run fewer at a time) and
# `--shard-count`, since a pod's environment gives its index but not the Job's size.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rememnav-runs
spec:
  # Every pod of the Job writes its own shard directory, possibly from different nodes.
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: rememnav-eval
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  # A pod that fails is replaced; the new one resumes its shard's run directory.
  backoffLimit: 16
  template:
    spec:
      restartPolicy: Never
      securityContext:
        # The image's user (Dockerfile); fsGroup makes the volume writable for it.
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: eval
          image: rememnav:0.1.0
          # The image's entrypoint is `rememnav`; these are its arguments. `$(VAR)` is expanded
          # by Kubernetes only for variables in this container's `env`, so JOB_COMPLETION_INDEX
          # is declared below (the Job controller injects the same variable itself on
          # Kubernetes 1.22+, and leaves a declared one as it is). `rememnav` reads it too:
          # `--shard auto` takes the shard from it and the count from `--shard-count`.
          args:
            - eval
            - --shard
            - auto
            - --shard-count
            - "8"
            - --out
            - /runs/eval/shard-$(JOB_COMPLETION_INDEX)
            - --reasoner
            - openai
            - --vlm-url
            - http://vlm.example.internal:8000/v1
            - --vlm-model
            - qwen2.5-vl-7b-instruct
            - --ram-url
            - http://ram.example.internal:8001
            - --no-record
          env:
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
            # The VLM's key (`--api-key-env`, default OPENAI_API_KEY) from a Secret, never
            # written here.
            - name: OPENAI_API_KEY
              valueFrom:
                secretKeyRef:
                  name: rememnav-api-keys
                  key: openai-api-key
            - name: NO_COLOR
              value: "1"
          resources:
            requests:
              cpu: "8"
              memory: 8Gi
            limits:
              memory: 16Gi
          volumeMounts:
            - name: runs
              mountPath: /runs
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: rememnav-runs
